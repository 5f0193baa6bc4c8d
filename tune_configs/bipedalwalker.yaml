# BipedalWalker with A3C vs A3C-TP exactly as the A3C-TP authors' continuous code runs it
# (docs/a3c.md, "The authors' continuous setting"): 2 x 3 = 6 trials.
# - env: BipedalWalker-v3 with observations clipped to [-3.15, 3.15] and rescaled onto [-10, 10],
#   rewards clipped to [-1, 1] for training (episodes.csv records the env's own, unclipped returns).
# - network: their 4 x Conv1d (LeakyReLU 0.1) + LSTM(128) with their initialisation (paper_bipedal).
# - policy: their Gaussian (softsign mean, softplus variance); Adam lr 1e-4 with AMSGrad; sums over
#   each 20-step rollout (A3C's default loss), no gradient clipping.
# - TP: their linear head regressing the unclipped i/N, lambda_TP 0.5 on the TP mean.
# Compute at the paper's scale: 9 CPUs per trial (8 workers + learner) for 5 hours,
# i.e. 54 CPUs for 5 hours. Shrink with e.g. --set seeds=[0]
# --set resources.env_runners=1 --set resources.cpus_per_trial=2 --set stop.wall_time_s=600.
# K (resources.envs_per_env_runner) stays 1: the paper's A3C, one env per actor-learner; K > 1
# batches each worker's envs into one gradient (A2C-like within a worker) and would change the study.
name: bipedalwalker
algorithm: A3C
env:
  id: rl_tp/PaperBipedalWalker-v0
  config: {observation_clip: 3.15, observation_range: 10.0, reward_clip: 1.0}
network: paper_bipedal
# Units: tp.coeff is lambda_TP in the paper's units: A3C's default loss sums its terms over each
# rollout as the authors' code does, and weighs the TP mean squared error by tp.coeff (docs/tp.md).
tp:
  coeff: {grid_search: [0.0, 0.5]}
  head: linear
  clip: false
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
    optimizer: adam_amsgrad
  rl_module:
    model_config: {box_policy: softplus_variance}
