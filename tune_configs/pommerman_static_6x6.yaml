# Mini Pommerman against the Static opponent at workstation scale: A3C vs A3C-TP, 2 x 5 = 10 trials.
# The setting was chosen on the A3C baseline (tp.coeff 0) with tuning seeds 100-103 and then frozen
# (search log: benchmarks/RESULTS.md, session 4, "Tuning log"). Seeds 10-14 are the evaluation
# seeds. They were not used to choose it. Seeds 0-1 were seen under a first freeze, since withdrawn.
# Compute: 1 CPU per trial, 2 trials at a time on a 2-core machine; each trial stops at
# stop.env_steps. Read it with: rl-tp analyze results/pommerman_static_6x6
# What differs from the paper's 8x8 study (tune_configs/pommerman_static.yaml), and why:
# - a 6x6 board with 4 rigid and 4 wooden walls (2 items): the paper's 8x8 takes A3C about a
#   million episodes against Static, out of a workstation's reach;
# - gamma 0.999: at RLlib's 0.99 the step-limit's -1 (800 steps away) is discounted to ~0 while a
#   bomb mostly kills the bomber at once, so A3C learns to stop bombing and never wins;
# - K = 8 envs per actor-learner (one gradient over 8 x t_max steps): 4-5x the env steps per
#   second of K = 1 on 2 cores (benchmarks/RESULTS.md), which is what fits the study in the budget;
# - lr 5e-4 (Adam) and entropy 0.03: the paper's 1e-4 is for runs of tens of millions of steps.
#   At lr 1e-3 with entropy 0.01, A3C reached a win rate of 0.6-0.7. It then drove the Bomb
#   action's probability to ~0 and never won again.
name: pommerman_static_6x6
algorithm: A3C
env:
  id: rl_tp/MiniPommerman-v0
  config: {opponent: static, board_size: 6, num_rigid: 4, num_wood: 4, num_items: 2}
network: paper_pommerman
# Units: tp.coeff is lambda_TP in the paper's units: A3C's default loss sums its terms over each
# rollout as the authors' code does, and weighs the TP mean squared error by tp.coeff (docs/tp.md).
# The session-4 results of this file (benchmarks/results/learning_pommerman_static_6x6.json) came
# from the all-means A3C loss, where tp.coeff 0.5 was about 10 in these units.
tp:
  coeff: {grid_search: [0.0, 0.5]}
seeds: [10, 11, 12, 13, 14]
stop:
  env_steps: 800000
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
report: {window: 500, win_rate_target: 0.6}
rllib:
  training:
    lr: 5.0e-4
    gamma: 0.999
    t_max: 20
    entropy_coeff: 0.03
  reporting:
    min_time_s_per_iteration: 5
