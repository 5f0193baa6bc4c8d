"""The analysis commands' defaults, in a module that imports nothing: what `--help` prints.

`rl-tp analyze` and `rl-tp probe` show these in their help and use them as defaults; the modules
that do the work (curves, stats, calibration, evaluation, probe) import torch, RLlib or pandas,
which took `rl-tp analyze --help` about 5 s. Each module that uses a default imports it from here.
"""

DEFAULT_WINDOW = 50
"""The paper's window for Atari and BipedalWalker (100 for the lambda study, 5,000 for Pommerman)."""

BOOTSTRAP_RESAMPLES = 10_000
"""Resamples of every bootstrap interval of the study statistics (`rl_tp.analysis.stats`)."""

CALIBRATION_EPISODES = 5
"""Episodes each TP seed's final checkpoint plays for the calibration plot."""

GREEDY, SAMPLED = "greedy", "sampled"
MODES = (GREEDY, SAMPLED)
"""`greedy`: the policy's most likely action; `sampled`: an action drawn from it (how it acts in training)."""

HELD_OUT_FRACTION = 0.3
"""The probe's share of episodes held out from fitting."""
FIT_STEPS = 2000
"""Optimiser steps of the probe's fresh network."""
MIN_EPISODES = 4
"""Two fit episodes (the ridge's cross-validation needs two) and two held out, at the very least."""
PROBE_RESAMPLES = 2000
"""Bootstrap resamples (over held-out episodes) of the probe's intervals."""
