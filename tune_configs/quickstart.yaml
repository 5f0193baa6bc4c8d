# Quickstart: A3C vs A3C-TP on CartPole, 2 TP coefficients x 2 seeds = 4 trials.
# Compute: a few minutes on a 2-CPU laptop (1 CPU per trial, 2 trials at a time).
# Run: python -m rl_tp.tune tune_configs/quickstart.yaml   (this is `make run`)
name: quickstart
algorithm: A3C
env:
  id: CartPole-v1
network: default            # RLlib's default MLP
# Units: tp.coeff is lambda_TP in the paper's units: A3C's default loss sums its terms over each
# rollout as the authors' code does, and weighs the TP mean squared error by tp.coeff (docs/tp.md).
tp:
  coeff: {grid_search: [0.0, 0.5]}   # 0.0 is the A3C baseline
seeds: [0, 1]
stop:
  env_steps: 5.0e+4
  wall_time_s: 150           # per trial; 4 trials, 2 at a time
resources:
  env_runners: 1
  envs_per_env_runner: 1      # the paper's A3C (K=1); A3C's lean sampler is what makes it fast
  cpus_per_trial: 1          # the EnvRunner shares the trial's one CPU
checkpoint:
  frequency: 5
  keep: 2
rllib:
  training:
    lr: 1.0e-3
    t_max: 20
  reporting:
    min_time_s_per_iteration: 2
