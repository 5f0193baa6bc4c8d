# MinAtar, all five games: the check of the frozen A3C setting on the baseline (issue 24, item 1),
# A3C only (tp.coeff 0), 5 games x 2 tuning seeds = 10 trials.
# The setting is tune_configs/minatar_breakout_lambda.yaml's (frozen on Breakout in session 7,
# benchmarks/RESULTS.md), unchanged: lr 2e-3, K = 8, t_max 20, gamma 0.99, entropy 0.01,
# 1M env steps per trial; only env.config.game is swept. The paper used one setting for all of
# its Atari games, and so does this study.
# Seeds 100-101 are tuning seeds (Breakout's own tuning seeds): the evaluation seeds of
# minatar_games.yaml (40-44) are never used to check or choose a setting.
# It passes when the baseline learns each game well above random play: per game, each seed's
# final return (mean of its last 10% of episodes) at least twice random play's mean return
# (benchmarks/results/minatar_random_2026-12-17.jsonl). If a game fails, adjust the setting once
# for all five games, run this check again, and only then freeze it in minatar_games.yaml.
# Compute: 1 CPU per trial, 2 trials at a time on a 2-core machine (a Breakout trial of 1M env
# steps took about 8 minutes on idle cores: about 40 minutes in all).
# Run and report (per game and over the games; random play as the zero of the normalised scores):
#   python benchmarks/learning.py --study tune_configs/minatar_games_check.yaml --calibration-episodes 0 \
#       --random-scores benchmarks/results/minatar_random_2026-12-17.jsonl
name: minatar_games_check
algorithm: A3C
env:
  id: rl_tp/MinAtar-v0
  config:
    game: {grid_search: [breakout, asterix, freeway, seaquest, space_invaders]}
    max_episode_steps: 10000
network: minatar
# Units: tp.coeff is lambda_TP in the paper's units (A3C's default loss sums its terms over each
# rollout as the authors' code does; docs/tp.md). 0 is the A3C baseline, exactly.
tp:
  coeff: 0.0
seeds: [100, 101]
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
