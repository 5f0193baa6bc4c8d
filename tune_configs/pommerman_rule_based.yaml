# Mini Pommerman against rule-based opponents, A3C vs A3C-TP: 2 x 3 = 6 trials.
# Compute at the paper's scale: 25 CPUs per trial (24 workers + learner) for 3 days,
# i.e. 150 CPUs for 3 days. Shrink with e.g. --set seeds=[0]
# --set resources.env_runners=1 --set resources.cpus_per_trial=2 --set stop.wall_time_s=600.
# K (resources.envs_per_env_runner) stays 1: the paper's A3C, one env per actor-learner; K > 1
# batches each worker's envs into one gradient (A2C-like within a worker) and would change the study.
name: pommerman_rule_based
algorithm: A3C
env:
  id: rl_tp/MiniPommerman-v0
  config:
    opponent: rule_based
network: paper_pommerman
# Units: tp.coeff is lambda_TP in the paper's units: A3C's default loss sums its terms over each
# rollout as the authors' code does, and weighs the TP mean squared error by tp.coeff (docs/tp.md).
tp:
  coeff: {grid_search: [0.0, 0.5]}
seeds: [0, 1, 2]
stop:
  wall_time_s: 259200        # 3 days per trial
resources:
  env_runners: 24
  cpus_per_trial: 25
checkpoint:
  frequency: 50
  keep: 3
failures:
  max_failures: 5
rllib:
  training:
    lr: 1.0e-4
    optimizer: adam
