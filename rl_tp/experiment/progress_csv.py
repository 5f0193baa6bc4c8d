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

Reading, the replay filter and the atomic rewrite are `rl_tp.experiment.tables`,
shared with `episodes.csv`.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Dict, List

from ray.tune.logger import CSVLoggerCallback
from ray.tune.utils import flatten_dict

from rl_tp.experiment import tables


class ResumableCSVLoggerCallback(CSVLoggerCallback):
    """`progress.csv` whose rows match its header, hold each iteration once and gain the columns that appear late."""

    def __init__(self) -> None:
        super().__init__()
        self._last_logged: Dict = {}

    def log_trial_result(self, iteration: int, trial, result: Dict) -> None:
        if trial not in self._trial_files:
            self._setup_trial(trial)
        path = Path(trial.local_path, tables.PROGRESS_FILE)
        current = result.get(tables.ITERATION)
        last = self._last_logged.get(trial)
        if last is None and self._trial_continue.get(trial):  # Continuing a file an earlier session wrote.
            last = tables.last_iteration(path)
        if current is not None and last is not None and int(current) <= last and tables.read_table(path)[0]:
            # Restarted from an older checkpoint: the replayed iterations' rows go first.
            self._reopen_after(trial, path, lambda: tables.drop_replayed(path, int(current)))
        if self._trial_csv.get(trial) is None and self._trial_continue.get(trial):
            header, _ = tables.read_table(path)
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
            header = list(writer.fieldnames) + new_keys

            def widen() -> List[str]:
                tables.write_table(path, header, tables.read_table(path)[1])
                return header

            self._reopen_after(trial, path, widen)

    def _reopen_after(self, trial, path: Path, rewrite) -> None:
        """Close the trial's file, let `rewrite()` replace it (it returns the header), and keep appending under that header."""
        self._trial_files[trial].close()
        header = rewrite()
        self._trial_files[trial] = path.open("at")
        self._trial_continue[trial] = True
        self._trial_csv[trial] = csv.DictWriter(self._trial_files[trial], header, restval="")
