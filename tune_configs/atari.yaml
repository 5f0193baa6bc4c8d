# The paper's Atari experiment: A3C vs A3C-TP on six games, 6 x 2 x 3 = 36 trials.
# Protocol (the rl_tp/PaperAtari-v0 defaults): sticky actions with repeat probability
# 0.25, stochastic frame skipping of 2-4 frames, no reward clipping, game over (not
# life loss) ends the episode, single 80x80 grayscale frames (the LSTM carries history).
# Compute at the paper's scale: 9 CPUs per trial (8 workers + learner) for 3 days of
# wall time, i.e. 36 x 9 = 324 CPUs for 3 days, or fewer CPUs and longer with
# resources.concurrent_trials. Shrink to try it on a laptop:
#   python -m rl_tp.tune tune_configs/atari.yaml --set seeds=[0] \
#     --set resources.env_runners=1 --set resources.cpus_per_trial=2 --set stop.wall_time_s=600
# K (resources.envs_per_env_runner) stays 1: the paper's A3C, one env per actor-learner; K > 1
# batches each worker's envs into one gradient (A2C-like within a worker) and would change the study.
name: atari
algorithm: A3C
env:
  id: rl_tp/PaperAtari-v0
  config:
    game: {grid_search: [Pong, Breakout, CrazyClimber, Qbert, BeamRider, SpaceInvaders]}
network: paper_atari
# Units: tp.coeff is lambda_TP in the paper's units: A3C's default loss sums its terms over each
# rollout as the authors' code does, and weighs the TP mean squared error by tp.coeff (docs/tp.md).
tp:
  coeff: {grid_search: [0.0, 0.5]}
  estimator: mean
  window: 100
seeds: [0, 1, 2]
stop:
  wall_time_s: 259200        # 3 days per trial
resources:
  env_runners: 8
  envs_per_env_runner: 1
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
