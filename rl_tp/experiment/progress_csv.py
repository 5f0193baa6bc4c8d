"""Tune's `progress.csv` logger, fixed for resumed trials.

Ray 2.61's `CSVLoggerCallback` continues a resumed trial's file without a
header, but takes the column order from the resumed session's first result;
when that differs from the original header (RLlib's result keys come in a
different order after a restore) the new rows land under the wrong columns.
This subclass reads the header the file already has and keeps writing under
it. It touches the parent's private per-trial tables, which is why the Ray
version is pinned.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Dict

from ray.tune.logger import CSVLoggerCallback
from ray.tune.result import EXPR_PROGRESS_FILE


class ResumableCSVLoggerCallback(CSVLoggerCallback):
    """`progress.csv` whose rows always match its header, also after `--resume`."""

    def log_trial_result(self, iteration: int, trial, result: Dict) -> None:
        if trial not in self._trial_files:
            self._setup_trial(trial)
        if self._trial_csv.get(trial) is None and self._trial_continue.get(trial):
            with Path(trial.local_path, EXPR_PROGRESS_FILE).open(newline="") as handle:
                header = next(csv.reader(handle), None)
            if header:
                self._trial_csv[trial] = csv.DictWriter(self._trial_files[trial], header, restval="")
        super().log_trial_result(iteration, trial, result)
