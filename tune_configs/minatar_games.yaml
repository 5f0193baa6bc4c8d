# MinAtar, all five games: the paper's Atari table at workstation scale (issue 24, item 2),
# A3C vs A3C-TP at lambda_TP 0.5, 5 games x 2 arms x 5 evaluation seeds = 50 trials.
# FROZEN on 2026-12-17, before its first trial ran: tune_configs/minatar_games_check.yaml passed
# unchanged (the A3C baseline on the tuning seeds 100-101, code 419ef97). Every seed's final
# return was 11x (Space Invaders) to 153x (Freeway) random play's, at least 2x in every game as
# the check asks (benchmarks/results/learning_minatar_games_check.json, benchmarks/RESULTS.md
# session 11). The setting is that check's (minatar_breakout_lambda.yaml's, unchanged: lr 2e-3,
# K = 8, t_max 20, gamma 0.99, entropy 0.01, 1M env steps per trial); never change it here.
# Seeds 40-44 are fresh evaluation seeds: no setting was chosen on them, and the earlier
# Breakout studies' seeds (20-24, 30-32) are not reused.
# How to read it: per game, TP - baseline final return and AUC with 95% bootstrap intervals
# (5 seeds per arm), Welch's p and P(improvement) (the chance a TP seed beats a baseline seed;
# 0.5 is no difference); over the five games, rliable's IQM of normalised final returns per arm
# (0 = random play, 1 = the baseline's mean in that game) with 95% stratified-bootstrap intervals,
# and the probability of improvement averaged over games. TP "helped" a game only where the
# interval of the difference excludes 0; Freeway's episodes have a fixed length (its TP target
# is a pure clock), a control case.
# Compute: 1 CPU per trial, 2 trials at a time on a 2-core machine. In the check a trial of 1M env
# steps took 6.5-7 minutes on every game (two at a time): about 3 hours in all; resumable with --resume.
# Run and report (the TP head's calibration on each TP seed's final checkpoint included):
#   python benchmarks/learning.py --study tune_configs/minatar_games.yaml \
#       --random-scores benchmarks/results/minatar_random_2026-12-17.jsonl
name: minatar_games
algorithm: A3C
env:
  id: rl_tp/MinAtar-v0
  config:
    game: {grid_search: [breakout, asterix, freeway, seaquest, space_invaders]}
    max_episode_steps: 10000
network: minatar
# Units: tp.coeff is lambda_TP in the paper's units: A3C's default loss sums the policy, value and
# entropy terms over each env's 20-step rollout as the authors' code does, and weighs the TP mean
# squared error by tp.coeff as it stands (docs/tp.md). 0.5 is the paper's lambda_TP.
tp:
  coeff: {grid_search: [0.0, 0.5]}
seeds: [40, 41, 42, 43, 44]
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
# How it is scored (rl-tp analyze and benchmarks/learning.py read this; docs/studies.md, report:).
# No threshold: the games' returns differ, so steps to threshold is per game the baseline's mean final return.
report: {window: 100}
rllib:
  training:
    lr: 2.0e-3
    gamma: 0.99
    t_max: 20
    entropy_coeff: 0.01
  reporting:
    min_time_s_per_iteration: 5
