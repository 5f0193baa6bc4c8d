"""Studies: one YAML file describes a whole (setting x lambda_TP x seed) experiment.

`schema` validates the file, `build` turns one trial's settings into an RLlib
`AlgorithmConfig`, `runner` hands everything to Ray Tune; the other modules
each add one piece of the run (episode records, metrics, progress, summary,
dashboard). `python -m rl_tp.tune` is the command-line entry point.
"""
