# BipedalWalker, the A3C-TP authors' continuous setting: the check on the baseline (issue 35, item 1),
# A3C only (tp.coeff 0), 2 tuning seeds = 2 trials.
# The setting is tune_configs/bipedalwalker.yaml's, the authors' (docs/a3c.md, "The authors'
# continuous setting"): rl_tp/PaperBipedalWalker-v0 (observations clipped to [-3.15, 3.15] and
# rescaled onto [-10, 10], rewards clipped to [-1, 1] for training), paper_bipedal, their Gaussian,
# Adam lr 1e-4 with AMSGrad, t_max 20, sums over the rollout, gamma 0.99, entropy 0.01, and their
# linear TP head on unclipped targets (inert at tp.coeff 0; frozen with the rest for the A3C-TP arm).
# Scaled to 2 cores: 2 workers x K = 8 envs each (the paper: 8 workers x 1 env for 5 hours), 5M env
# steps per trial (the study's budget), both trials at once (1 CPU each).
# Seeds 100-101 are tuning seeds: the evaluation's seeds are never used to check or choose a setting.
# It passes when the baseline's 100-episode mean return (the env's own, unclipped) reaches 200 within
# the budget. If it does not, change K, the worker count or lr here, on the baseline and these seeds
# only, say what and why, and run this check again; then freeze the setting in the evaluation's file.
# Ran 2026-12-23/24 (benchmarks/RESULTS.md, sessions 18-20): did not pass (+202 at best on seed 101,
# +190 on seed 100); lr 3e-4, chosen on seed 100, is frozen in tune_configs/bipedalwalker_eval.yaml.
# Run and report (benchmarks/RESULTS.md):
#   .venv/bin/rl-tp tune tune_configs/bipedalwalker_check.yaml        (--resume continues it)
#   python benchmarks/learning.py --study tune_configs/bipedalwalker_check.yaml --analyse-only --calibration-episodes 0
name: bipedalwalker_check
algorithm: A3C
env:
  id: rl_tp/PaperBipedalWalker-v0
  config: {observation_clip: 3.15, observation_range: 10.0, reward_clip: 1.0}
network: paper_bipedal
# Units: tp.coeff is lambda_TP in the paper's units: A3C's default loss sums its terms over each
# rollout as the authors' code does, and weighs the TP mean squared error by tp.coeff (docs/tp.md).
tp:
  coeff: 0.0
  head: linear
  clip: false
seeds: [100, 101]
stop:
  env_steps: 5000000
resources:
  env_runners: 2
  envs_per_env_runner: 8
  cpus_per_trial: 1
checkpoint:
  frequency: 20
  keep: 2
failures:
  max_failures: 3
# How it is scored (rl-tp analyze and benchmarks/learning.py read this; docs/studies.md, report:):
# the paper's 50-episode moving average for the curves is the figure's; the check reads 100 episodes.
report: {window: 100, threshold: 200}
rllib:
  training:
    lr: 1.0e-4
    optimizer: adam_amsgrad
    gamma: 0.99
    t_max: 20
    entropy_coeff: 0.01
  rl_module:
    model_config: {box_policy: softplus_variance}
