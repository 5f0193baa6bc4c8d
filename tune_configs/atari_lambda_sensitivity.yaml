# Sensitivity of A3C-TP to lambda_TP on Pong and Breakout: 2 x 4 x 3 = 24 trials.
# Same protocol and network as atari.yaml (sticky actions 0.25, frame skip 2-4,
# no reward clipping, game over ends the episode, 80x80 grayscale, LSTM).
# Compute at the paper's scale: 9 CPUs per trial for 1 day, i.e. 24 x 9 = 216 CPUs
# for a day. Shrink with e.g. --set seeds=[0] --set stop.wall_time_s=600
# --set resources.env_runners=1 --set resources.cpus_per_trial=2.
# K (resources.envs_per_env_runner) stays 1: the paper's A3C, one env per actor-learner; K > 1
# batches each worker's envs into one gradient (A2C-like within a worker) and would change the study.
name: atari_lambda_sensitivity
algorithm: A3C
env:
  id: rl_tp/PaperAtari-v0
  config:
    game: {grid_search: [Pong, Breakout]}
network: paper_atari
# Units: tp.coeff is lambda_TP in the paper's units: A3C's default loss sums its terms over each
# rollout as the authors' code does, and weighs the TP mean squared error by tp.coeff (docs/tp.md).
tp:
  coeff: {grid_search: [0.25, 0.5, 0.75, 1.0]}
seeds: [0, 1, 2]
stop:
  wall_time_s: 86400         # 1 day per trial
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
