# MinAtar, all five games: PPO vs PPO-TP at lambda_TP 0.5 (issue 24, item 3),
# 5 games x 2 arms x 5 evaluation seeds = 50 trials.
# NOT FROZEN. The PPO setting is tune_configs/minatar_games_ppo_check.yaml's, a starting point
# that is still to be checked on the baseline with the tuning seeds 100-101; this file is frozen
# only after that check has passed, with the check's final setting copied here identically (and,
# if PPO does not learn some games within the budget, only the games it learns, said here).
# Until then it is the plan, not evidence. The setting: 8 envs x 128 steps = 1,024 steps per
# update, 4 epochs of 256-step minibatches, lr 5e-4, gamma 0.99, GAE lambda 0.95, clip 0.2, no KL
# penalty, entropy 0.01, value loss 0.5, gradient norm 0.5, the minatar network; 1M env steps
# per trial. Seeds 40-44 are the evaluation seeds; no setting is chosen on them.
# How to read it: as tune_configs/minatar_games.yaml (A3C's table): per game, TP - baseline final
# return and AUC with 95% bootstrap intervals, Welch's p and P(improvement); over the games,
# rliable's IQM of normalised final returns per arm (0 = random play, 1 = the PPO baseline's mean
# in that game) with 95% stratified-bootstrap intervals, and the probability of improvement
# averaged over games. Freeway (a fixed episode length) is the control case.
# Compute: 1 CPU per trial, 2 trials at a time on a 2-core machine; the time per trial is
# measured by the check (resumable with --resume).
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
  env_runners: 1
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
