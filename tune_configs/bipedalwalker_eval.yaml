# BipedalWalker, the A3C-TP authors' continuous setting at workstation scale: the evaluation (issue 35,
# item 2), A3C vs A3C-TP at lambda_TP 0.5, 2 arms x 5 evaluation seeds = 10 trials.
# FROZEN on 2026-12-24, before its first trial ran. The setting is tune_configs/bipedalwalker_check.yaml's
# with one change chosen on the A3C baseline and tuning seed 100 only: lr 3e-4 instead of 1e-4.
# - The check (lr 1e-4, tuning seeds 100-101, 5M env steps each) did not pass: the 100-episode mean
#   return reached +202 on seed 101 (at 4.92M env steps) and +190 at best on seed 100
#   (benchmarks/results/learning_bipedalwalker_check.json, benchmarks/RESULTS.md session 20).
# - Why lr: with 2 workers x K = 8 envs and sums over each 20-step rollout, one Adam step is taken per
#   160 env steps, where the authors' 8 single-env workers took one per 20; Adam's step does not grow
#   with the batch, so the weights moved about 8 times less per env step. K = 1 would restore their
#   update rate but halve the env steps per second on 2 cores; a larger lr costs nothing.
# - The probe (seed 100, 1.5M env steps; benchmarks/results/tuning_bipedalwalker_lr_probe.json):
#   mean return over 1.25-1.5M env steps +62 at lr 3e-4, +24 at 1e-3, -47 at 1e-4 (which reached
#   +64 only at 2.25-2.5M). lr 3e-4 was ahead of both from 0.5M on.
# Never change the setting here. Seeds 50-54 are fresh evaluation seeds: no setting was chosen on them.
# Everything else is the authors' (docs/a3c.md, "The authors' continuous setting"): observations
# clipped to [-3.15, 3.15] and rescaled onto [-10, 10], rewards clipped to [-1, 1] for training
# (episodes.csv records the env's own returns), paper_bipedal, their Gaussian, Adam with AMSGrad,
# t_max 20, sums over the rollout, gamma 0.99, entropy 0.01, their linear TP head on unclipped targets.
# Scaled to 2 cores: 2 workers x K = 8 envs each, 1 CPU per trial, 5M env steps per trial.
# How to read it (benchmarks/learning.py): per arm the final return (mean over each seed's last 10% of
# episodes), the AUC and the env steps to a 100-episode mean of 200, each with a 95% bootstrap interval,
# Welch's p and P(improvement); the across-seed standard deviation of the final return per arm and the
# bootstrap interval of its TP / baseline ratio (the paper's "lower variance"); the TP head's calibration
# on each TP seed's final checkpoint. The curves as the paper's figure: `rl-tp analyze --window 50`.
# Compute: two trials at a time take about 1.9 hours per 5M env steps here, about 9.5 hours for the
# ten. Run it seed by seed, both arms of a seed at once, so that a partial study compares the arms on
# the same seeds; each run is packed into benchmarks/results/studies/bipedalwalker_eval/ when it ends:
#   .venv/bin/rl-tp tune tune_configs/bipedalwalker_eval.yaml --set 'seeds=[50]' --name bipedalwalker_eval_s50
#   (then seeds=[51] ... [54]; --resume continues an interrupted run)
#   python benchmarks/study_archive.py pack tune_configs/bipedalwalker_eval.yaml results/bipedalwalker_eval_s50
#   python benchmarks/study_archive.py unpack tune_configs/bipedalwalker_eval.yaml --into results
#   python benchmarks/learning.py --study tune_configs/bipedalwalker_eval.yaml --analyse-only
name: bipedalwalker_eval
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
seeds: [50, 51, 52, 53, 54]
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
report: {window: 100, threshold: 200}
rllib:
  training:
    lr: 3.0e-4
    optimizer: adam_amsgrad
    gamma: 0.99
    t_max: 20
    entropy_coeff: 0.01
  rl_module:
    model_config: {box_policy: softplus_variance}
