"""Tune's `progress.csv` logger, fixed for resumed trials.

Ray 2.61's `CSVLoggerCallback` continues a resumed trial's file without a
header, but takes the column order from the resumed session's first result;
when that differs from the original header (RLlib's result keys come in a
different order after a restore) the new rows land under the wrong columns.
This subclass reads the header the file already has and keeps writing under
it. It touches the parent's private per-trial tables, which is why the Ray
version is pinned.

A trial that restarts from a checkpoint older than its last logged row (the
driver or the trial's node died after a result was logged but before its
checkpoint was registered) replays those iterations; their earlier rows are
dropped first, so every iteration appears once.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from ray.tune.logger import CSVLoggerCallback
from ray.tune.result import EXPR_PROGRESS_FILE, TRAINING_ITERATION


class ResumableCSVLoggerCallback(CSVLoggerCallback):
    """`progress.csv` whose rows always match its header, also after `--resume`, and hold each iteration once."""

    def __init__(self) -> None:
        super().__init__()
        self._last_logged: Dict = {}

    def log_trial_result(self, iteration: int, trial, result: Dict) -> None:
        if trial not in self._trial_files:
            self._setup_trial(trial)
        path = Path(trial.local_path, EXPR_PROGRESS_FILE)
        current = result.get(TRAINING_ITERATION)
        last = self._last_logged.get(trial)
        if last is None and self._trial_continue.get(trial):  # Continuing a file an earlier session wrote.
            header, rows = _read(path)
            last = max(_iterations(rows, header), default=None)
        if current is not None and last is not None and int(current) <= last:
            # Restarted from an older checkpoint: the replayed iterations' rows go first.
            header, rows = _read(path)
            if header:
                column = header.index(TRAINING_ITERATION) if TRAINING_ITERATION in header else None
                kept = rows if column is None else _rows_before(rows, column, int(current))
                self._trial_files[trial].close()
                temporary = path.with_suffix(".csv.tmp")
                with temporary.open("w", newline="") as handle:
                    writer = csv.writer(handle)
                    writer.writerow(header)
                    writer.writerows(kept)
                os.replace(temporary, path)
                self._trial_files[trial] = path.open("at")
                self._trial_continue[trial] = True
                self._trial_csv[trial] = csv.DictWriter(self._trial_files[trial], header, restval="")
        if self._trial_csv.get(trial) is None and self._trial_continue.get(trial):
            header, _ = _read(path)
            if header:
                self._trial_csv[trial] = csv.DictWriter(self._trial_files[trial], header, restval="")
        super().log_trial_result(iteration, trial, result)
        if current is not None:
            self._last_logged[trial] = int(current)


def _read(path: Path) -> Tuple[Optional[List[str]], List[List[str]]]:
    if not path.exists():
        return None, []
    with path.open(newline="") as handle:
        reader = csv.reader(handle)
        return next(reader, None), list(reader)


def _iterations(rows: List[List[str]], header: Optional[List[str]]) -> List[int]:
    if not header or TRAINING_ITERATION not in header:
        return []
    column = header.index(TRAINING_ITERATION)
    found = []
    for row in rows:
        try:
            found.append(int(float(row[column])))
        except (IndexError, ValueError):
            pass
    return found


def _rows_before(rows: List[List[str]], column: int, iteration: int) -> List[List[str]]:
    """The rows of iterations before `iteration` (rows without a readable iteration are kept)."""
    kept = []
    for row in rows:
        try:
            if int(float(row[column])) >= iteration:
                continue
        except (IndexError, ValueError):
            pass
        kept.append(row)
    return kept
