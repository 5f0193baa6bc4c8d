# The Atari experiment with IMPALA vs IMPALA-TP (the scalable variant) on six games, 6 x 2 x 3 = 36 trials.
# Protocol (the rl_tp/PaperAtari-v0 defaults): sticky actions with repeat probability
# 0.25, stochastic frame skipping of 2-4 frames, no reward clipping, game over (not
# life loss) ends the episode, single 80x80 grayscale frames (the LSTM carries history).
# Compute at the paper's scale: 10 CPUs per trial (8 EnvRunners, the main process and
# IMPALA's one learner process) for 3 days of wall time, i.e. 36 x 10 = 360 CPUs for
# 3 days, or fewer CPUs and longer with
# resources.concurrent_trials. Shrink to try it on a laptop:
#   python -m rl_tp.tune tune_configs/impala_atari.yaml --set seeds=[0] \
#     --set resources.env_runners=1 --set resources.cpus_per_trial=2 --set stop.wall_time_s=600 \
#     --set rllib.learners.num_learners=0   # the learner then runs in the main process
name: impala_atari
algorithm: IMPALA
env:
  id: rl_tp/PaperAtari-v0
  config:
    game: {grid_search: [Pong, Breakout, CrazyClimber, Qbert, BeamRider, SpaceInvaders]}
network: paper_atari
# Units: tp.coeff is lambda_TP in the paper's units: IMPALA's loss is a mean over the batch, so
# the TP mean squared error is weighed tp.coeff / 20, the paper's per-step balance (docs/tp.md).
tp:
  coeff: {grid_search: [0.0, 0.5]}
  estimator: mean
  window: 100
seeds: [0, 1, 2]
stop:
  wall_time_s: 259200        # 3 days per trial
resources:
  env_runners: 8
  envs_per_env_runner: 4      # IMPALA batches rollouts anyway: 4 envs per EnvRunner is faster and
                               # leaves the study's meaning (train batch, V-trace) unchanged
  cpus_per_trial: 9
checkpoint:
  frequency: 50
  keep: 3
failures:
  max_failures: 5
rllib:
  training:
    lr: 1.0e-4
