# BipedalWalker-v3 with A3C vs A3C-TP: 2 x 3 = 6 trials. The continuous action space
# gives a Gaussian policy; the paper's network is a 1-D conv + LSTM(128) trunk.
# Compute at the paper's scale: 9 CPUs per trial (8 workers + learner) for 5 hours,
# i.e. 54 CPUs for 5 hours. Shrink with e.g. --set seeds=[0]
# --set resources.env_runners=1 --set resources.cpus_per_trial=2 --set stop.wall_time_s=600.
# K (resources.envs_per_env_runner) stays 1: the paper's A3C, one env per actor-learner; K > 1
# batches each worker's envs into one gradient (A2C-like within a worker) and would change the study.
name: bipedalwalker
algorithm: A3C
env:
  id: BipedalWalker-v3
network: paper_bipedal
# Units: tp.coeff is lambda_TP in the paper's units: A3C's default loss sums its terms over each
# rollout as the authors' code does, and weighs the TP mean squared error by tp.coeff (docs/tp.md).
tp:
  coeff: {grid_search: [0.0, 0.5]}
seeds: [0, 1, 2]
stop:
  wall_time_s: 18000         # 5 hours per trial
resources:
  env_runners: 8
  cpus_per_trial: 9
checkpoint:
  frequency: 50
  keep: 3
failures:
  max_failures: 5
rllib:
  training:
    lr: 1.0e-4
    optimizer: adam
