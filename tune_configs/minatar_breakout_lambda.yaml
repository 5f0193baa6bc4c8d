# MinAtar Breakout: the paper's lambda_TP sensitivity (it swept lambda_TP on Pong and Breakout),
# A3C and A3C-TP at lambda_TP 0.25, 0.5, 0.75 and 1, 5 x 3 = 15 trials.
# Units: tp.coeff is lambda_TP in the paper's units. A3C's loss is the authors' (the policy, value
# and entropy terms summed over each env's 20-step rollout, averaged over the K envs; the TP term
# the mean squared error over those steps), so tp.coeff weighs the TP MSE as it stands (docs/tp.md).
# The setting is tune_configs/minatar_breakout.yaml's, frozen on the A3C baseline in session 7
# (benchmarks/RESULTS.md), unchanged: lr 2e-3, K = 8, t_max 20, gamma 0.99, entropy 0.01,
# 1M env steps per trial. Seeds 30-32 are fresh: no setting was chosen on them, and the
# all-means study's evaluation seeds (20-24) are not reused.
# "Learned" is the frozen study's: a 100-episode moving-average return of at least 5.
# Compute: 1 CPU per trial, 2 trials at a time on a 2-core machine (about 1 hour in all).
# Run and report: python benchmarks/learning.py --study tune_configs/minatar_breakout_lambda.yaml
name: minatar_breakout_lambda
algorithm: A3C
env:
  id: rl_tp/MinAtar-v0
  config: {game: breakout, max_episode_steps: 10000}
network: minatar
tp:
  coeff: {grid_search: [0.0, 0.25, 0.5, 0.75, 1.0]}
seeds: [30, 31, 32]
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
# How it is scored (rl-tp analyze and benchmarks/learning.py read this; docs/studies.md, report:)
report: {window: 100, threshold: 5}
rllib:
  training:
    lr: 2.0e-3
    gamma: 0.99
    t_max: 20
    entropy_coeff: 0.01
  reporting:
    min_time_s_per_iteration: 5
