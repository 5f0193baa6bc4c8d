"""What a running study leaves on disk or shows: the callbacks Tune and RLlib call during a run.

`episodes` records every training episode into `episodes.csv` (with its
`outcome`, `outcomes`), `tables` names those files and their columns and
rewrites them atomically, `progress_csv` writes `progress.csv` right for
resumed trials, `progress` adds the budget share and ETA to Tune's live table,
`metrics` fills in the TP columns and mirrors them as Ray gauges,
`tensorboard` logs scalars only, and `logging_callbacks` adds the optional
W&B / MLflow trackers.

These callbacks know nothing of the study file: the runner (`rl_tp.cli.runner`)
gives them what they need (the stop budget, the tracker options). The analysis
reads what they write by the names in `tables` and `outcomes`.

May import: `rl_tp.tp` (an episode's length, as TP counts it) and the
foundation modules.
"""
