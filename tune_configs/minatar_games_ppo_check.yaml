# MinAtar, all five games: the check of a PPO setting on the baseline (issue 24, item 3),
# PPO only (tp.coeff 0), 5 games x 2 tuning seeds = 10 trials.
# NOT FROZEN. This PPO setting is a starting point, to be checked on the baseline with the tuning
# seeds before any TP trial runs; no run of it exists yet. It is the usual Atari PPO recipe made
# MinAtar-sized: 8 envs x 128 steps = 1,024 steps per update (as benchmarks/throughput.py runs
# PPO on conv networks), 4 epochs of 256-step minibatches, lr 5e-4 (Adam), gamma 0.99, GAE
# lambda 0.95, clip 0.2, no KL penalty, entropy 0.01, value loss 0.5, gradient norm clipped at
# 0.5; the minatar network (vf_share_layers, as for A3C); 1M env steps per trial.
# It passes when the baseline learns each game well above random play: per game, each seed's
# final return at least twice random play's mean return (benchmarks/results/minatar_random_2026-12-17.jsonl).
# If some games fail, adjust the setting once for all games (or keep the games PPO learns within the
# budget and say which), run this check again, and only then freeze it in minatar_games_ppo.yaml.
# Seeds 100-101 are tuning seeds; minatar_games_ppo.yaml's evaluation seeds (40-44) are not used here.
# Compute: PPO's learner runs in the trial's main process: 1 CPU per trial, 2 trials at a time on
# a 2-core machine; the time per trial is not measured yet (expect several minutes).
# Run and report:
#   python benchmarks/learning.py --study tune_configs/minatar_games_ppo_check.yaml --calibration-episodes 0 \
#       --random-scores benchmarks/results/minatar_random_2026-12-17.jsonl
name: minatar_games_ppo_check
algorithm: PPO
env:
  id: rl_tp/MinAtar-v0
  config:
    game: {grid_search: [breakout, asterix, freeway, seaquest, space_invaders]}
    max_episode_steps: 10000
network: minatar
# Units: tp.coeff is lambda_TP in the paper's units: on RLlib's mean-reduced PPO loss the TP mean
# squared error is weighed tp.coeff / 20 (docs/tp.md). 0 is RLlib's PPO, exactly.
tp:
  coeff: 0.0
seeds: [100, 101]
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
