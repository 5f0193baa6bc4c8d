"""Tune's `progress.csv` logger, fixed for resumed trials and for columns that appear late.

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

Tune also fixes the columns at a trial's first row. An iteration can end
before any EnvRunner or Learner reported (actors still starting on a busy
machine, an asynchronous algorithm's first call): without a fix every
`env_runners/*` and `learners/*` column would then be missing for the whole
trial. When a result brings keys the header lacks, the file is rewritten once
with the wider header, earlier rows left empty in the new columns.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from ray.tune.logger import CSVLoggerCallback
from ray.tune.result import EXPR_PROGRESS_FILE, TRAINING_ITERATION
from ray.tune.utils import flatten_dict


class ResumableCSVLoggerCallback(CSVLoggerCallback):
    """`progress.csv` whose rows match its header, hold each iteration once and gain the columns that appear late."""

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
                self._rewrite(trial, path, header, rows if column is None else _rows_before(rows, column, int(current)))
        if self._trial_csv.get(trial) is None and self._trial_continue.get(trial):
            header, _ = _read(path)
            if header:
                self._trial_csv[trial] = csv.DictWriter(self._trial_files[trial], header, restval="")
        self._widen_header(trial, path, result)
        super().log_trial_result(iteration, trial, result)
        if current is not None:
            self._last_logged[trial] = int(current)

    def _widen_header(self, trial, path: Path, result: Dict) -> None:
        """Rewrite the file with the new keys of `result` appended to its header."""
        writer = self._trial_csv.get(trial)
        if writer is None:  # No row yet: the parent takes the header from this result.
            return
        flat = flatten_dict({key: value for key, value in result.items() if key != "config"}, delimiter="/")
        new_keys = [key for key in flat if key not in writer.fieldnames]
        if new_keys:
            self._trial_files[trial].flush()
            _, rows = _read(path)
            self._rewrite(trial, path, list(writer.fieldnames) + new_keys, rows)

    def _rewrite(self, trial, path: Path, header: List[str], rows: List[List[str]]) -> None:
        """Replace the file atomically with `header` and `rows`, padded to the header; keep appending under it."""
        self._trial_files[trial].close()
        temporary = path.with_suffix(".csv.tmp")
        with temporary.open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(header)
            writer.writerows(row + [""] * (len(header) - len(row)) for row in rows)
        os.replace(temporary, path)
        self._trial_files[trial] = path.open("at")
        self._trial_continue[trial] = True
        self._trial_csv[trial] = csv.DictWriter(self._trial_files[trial], header, restval="")


def _read(path: Path) -> Tuple[Optional[List[str]], List[List[str]]]:
    if not path.exists():
        return None, []
    with path.open(newline="") as handle:
        reader = csv.reader(handle)
        return next(reader, None), list(reader)


def _iteration_of(row: List[str], column: int) -> Optional[int]:
    """The row's training iteration, or None where it is missing or unreadable."""
    try:
        return int(float(row[column]))
    except (IndexError, ValueError):
        return None


def _iterations(rows: List[List[str]], header: Optional[List[str]]) -> List[int]:
    if not header or TRAINING_ITERATION not in header:
        return []
    column = header.index(TRAINING_ITERATION)
    return [i for i in (_iteration_of(row, column) for row in rows) if i is not None]


def _rows_before(rows: List[List[str]], column: int, iteration: int) -> List[List[str]]:
    """The rows of iterations before `iteration` (rows without a readable iteration are kept)."""
    return [row for row in rows if (found := _iteration_of(row, column)) is None or found < iteration]
