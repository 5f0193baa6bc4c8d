# MinAtar Breakout, the second domain of the evidence: A3C vs A3C-TP, 2 x 5 = 10 trials.
# Why this game: it is the paper's case (an Atari game) made small enough to learn on 2 cores
# (10x10 planes, ~130k parameters, ~130,000 env steps/s simulated), and its episode ends when
# the agent misses the ball: the end is the agent's own failure, which is what TP predicts.
# The setting was chosen on the A3C baseline (tp.coeff 0) with tuning seeds 100-101 and then
# frozen before the TP arm ran (search log: benchmarks/RESULTS.md, session 7: lr 5e-4, 1e-3,
# 2e-3). Seeds 20-24 are the evaluation seeds; they were not used to choose it.
# "Learned" is fixed with it: a 100-episode moving-average return of at least 5 (random play
# scores 0.39 in 10-step episodes). Report: python benchmarks/learning.py --study tune_configs/minatar_breakout.yaml
# What differs from the paper's Atari setting (tune_configs/atari.yaml), and why:
# - MinAtar's own network (preset minatar: Conv16 3x3, FC128, no LSTM) and game, not ALE frames;
# - K = 8 envs per actor-learner, as in the Mini Pommerman workstation study;
# - lr 2e-3 (Adam): the paper's 1e-4 is for runs of tens of millions of steps.
# Compute: 1 CPU per trial, 2 trials at a time on a 2-core machine; each trial stops at
# stop.env_steps. Read it with: rl-tp analyze results/minatar_breakout
# (or: python benchmarks/learning.py --study tune_configs/minatar_breakout.yaml --analyse-only)
name: minatar_breakout
algorithm: A3C
env:
  id: rl_tp/MinAtar-v0
  config: {game: breakout, max_episode_steps: 10000}
network: minatar
# Units: tp.coeff is lambda_TP in the paper's units: A3C's default loss sums its terms over each
# rollout as the authors' code does, and weighs the TP mean squared error by tp.coeff (docs/tp.md).
# The session-7 results of this file (benchmarks/results/learning_minatar_breakout.json) came
# from the all-means A3C loss, where tp.coeff 0.5 was about 10 in these units.
tp:
  coeff: {grid_search: [0.0, 0.5]}
seeds: [20, 21, 22, 23, 24]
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
