# MinAtar, all five games: PPO vs PPO-TP at lambda_TP 0.5 (issue 24, item 3),
# 5 games x 2 arms x 5 evaluation seeds = 50 trials.
# FROZEN on 2026-12-17, before its first trial ran: tune_configs/minatar_games_ppo_check.yaml
# passed unchanged (the PPO baseline on the tuning seeds 100-101, code 419ef97, the last two
# trials resumed at 1f35d1c with no rl_tp change). Every seed's final return was 8.2x (Space
# Invaders) to 160x (Freeway) random play's, at least 2x in every game as the check asks
# (benchmarks/results/learning_minatar_games_ppo_check.json, benchmarks/RESULTS.md session 12),
# so all five games are run. The setting is the check's, copied identically: 8 envs x 128 steps =
# 1,024 steps per update, 4 epochs of 256-step minibatches, lr 5e-4, gamma 0.99, GAE lambda 0.95,
# clip 0.2, no KL penalty, entropy 0.01, value loss 0.5, gradient norm 0.5, the minatar network;
# 1M env steps per trial. One resource differs, not the algorithm: the sampling runs in the
# trial's own process (resources.env_runners 0) instead of one EnvRunner actor; PPO's iteration
# waits for its sample either way, and it measured 1.14x as fast (benchmarks/study_speed.py,
# RESULTS.md session 12). tests/studies/test_frozen_studies.py holds the two files to that.
# Never change the setting here. Seeds 40-44 are the evaluation seeds; no setting was chosen on them.
# How to read it: as tune_configs/minatar_games.yaml (A3C's table): per game, TP - baseline final
# return and AUC with 95% bootstrap intervals, Welch's p and P(improvement); over the games,
# rliable's IQM of normalised final returns per arm (0 = random play, 1 = the PPO baseline's mean
# in that game) with 95% stratified-bootstrap intervals, and the probability of improvement
# averaged over games. Freeway (a fixed episode length) is the control case.
# Compute: 1 CPU per trial, 2 trials at a time on a 2-core machine. In the check a trial took
# 14.5-17 minutes two at a time on idle cores (with one EnvRunner actor): about 5.5-6 hours in
# all at 1.14x; run it over sessions with --resume (Tune runs the 25 baseline trials first).
# Run and report:
#   python benchmarks/learning.py --study tune_configs/minatar_games_ppo.yaml \
#       --random-scores benchmarks/results/minatar_random_2026-12-17.jsonl
name: minatar_games_ppo
algorithm: PPO
env:
  id: rl_tp/MinAtar-v0
  config:
    game: {grid_search: [breakout, asterix, freeway, seaquest, space_invaders]}
    max_episode_steps: 10000
network: minatar
# Units: tp.coeff is lambda_TP in the paper's units: on RLlib's mean-reduced PPO loss the TP mean
# squared error is weighed tp.coeff / 20, so 0.5 weighs it 0.025, the paper's per-step balance
# (docs/tp.md). A starting point on PPO, not a value tuned for it.
tp:
  coeff: {grid_search: [0.0, 0.5]}
seeds: [40, 41, 42, 43, 44]
stop:
  env_steps: 1000000
resources:
  env_runners: 0             # the sampling in the trial's own process (the check: 1 EnvRunner actor)
  envs_per_env_runner: 8
  cpus_per_trial: 1
checkpoint:
  frequency: 20
  keep: 2
failures:
  max_failures: 3
# How it is scored (rl-tp analyze and benchmarks/learning.py read this; docs/studies.md, report:).
# No threshold: the games' returns differ, so steps to threshold is per game the baseline's mean final return.
report: {window: 100}
rllib:
  training:
    lr: 5.0e-4
    gamma: 0.99
    lambda_: 0.95
    train_batch_size_per_learner: 1024
    minibatch_size: 256
    num_epochs: 4
    clip_param: 0.2
    use_kl_loss: false
    entropy_coeff: 0.01
    vf_loss_coeff: 0.5
    grad_clip: 0.5
  reporting:
    min_time_s_per_iteration: 5
