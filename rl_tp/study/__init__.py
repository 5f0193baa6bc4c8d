"""The study definition: what one YAML file asks Ray Tune to run, checked before Ray starts.

A study is a whole (setting x lambda_TP x seed) experiment. `source` reads the
YAML with the line of every key, `overrides` applies `--set KEY=VALUE`,
`schema` validates it into a frozen `Study` (every bad input is one
`StudyError`, `errors`), `load` does those three in order, `search` turns its
sweeps into Tune's search space, `trials` names and lists the trials Tune will
create, `env_config` makes each trial's environment once so that the
environment itself checks its `env.config`, and `build` turns one trial's
settings into an RLlib config and the trainable Tune runs; `components` looks
up the algorithm, network preset and environments a study names.

Nothing here starts Ray or writes a file: running a study is `rl_tp.cli.runner`,
and what a run writes is `rl_tp.recording`.

May import: `rl_tp.tp` (the `tp:` section is its `TPOptions`; `build` turns
TP on), `rl_tp.recording` (`build` gives every trial the `EpisodeRecorder`,
so every trial a study builds writes `episodes.csv`), `rl_tp.algorithms` and
`rl_tp.models` (by name through `components`, when a study is checked or built
rather than when this package is imported), `rl_tp` (whose import registers
the environments) and the foundation modules. The recording never imports the
study.
"""
