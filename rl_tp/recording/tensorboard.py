"""TensorBoard gets the scalars of each result only.

Tune's `TBXLoggerCallback` tries to log lists as histograms; RLlib-style
results carry lists of records (A3C's `a3c/updates`: one tuple per update),
which TensorBoardX rejects with an "invalid value" warning on every
iteration. `ScalarTBXLoggerCallback` passes it only numbers (nested dicts
kept), and, given to Tune's `RunConfig(callbacks=...)`, replaces the default
TensorBoard logger. `result.json` and `progress.csv` still hold everything.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np
from ray.tune.logger import TBXLoggerCallback

KEEP_AS_IS = ("config",)
"""Result keys Tune's logger reads for itself (not logged as values)."""


def scalars_only(result: dict[str, Any]) -> dict[str, Any]:
    """`result` without lists, tuples, arrays, strings and other non-scalars, at any depth."""
    kept: dict[str, Any] = {}
    for key, value in result.items():
        if key in KEEP_AS_IS:
            kept[key] = value
        elif isinstance(value, dict):
            inner = scalars_only(value)
            if inner:
                kept[key] = inner
        elif isinstance(value, numbers.Number) and not isinstance(value, complex):
            kept[key] = value
        elif isinstance(value, np.ndarray) and value.ndim == 0 and np.issubdtype(value.dtype, np.number):
            kept[key] = value.item()
    return kept


class ScalarTBXLoggerCallback(TBXLoggerCallback):
    def log_trial_result(self, iteration: int, trial: Any, result: dict[str, Any]) -> None:
        super().log_trial_result(iteration, trial, scalars_only(result))
