"""Tune's `progress.csv`, written right for resumed trials and for columns that appear late.

Ray 2.61's `CSVLoggerCallback` continues a resumed trial's file without a
header, but takes the column order from the resumed session's first result;
when that differs from the original header (RLlib's result keys come in a
different order after a restore) the new rows land under the wrong columns.
This logger reads the header the file already has and keeps writing under it.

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

The logger implements Tune's public `LoggerCallback` hooks itself and keeps its
own per-trial files; it subclasses `CSVLoggerCallback` only so that Tune, which
adds a default CSV logger unless one of that type is given, adds no second
writer of the same file. Fetching a resumed trial's earlier file from the
run's storage is Tune's private helper (`rl_tp._seams.tune`).

Reading, the replay filter and the atomic rewrite are `rl_tp.recording.tables`,
shared with `episodes.csv`.
"""

from __future__ import annotations

import csv
import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from ray.tune.logger import CSVLoggerCallback
from ray.tune.utils import flatten_dict

from rl_tp._seams.tune import restore_trial_file
from rl_tp.recording import tables

if TYPE_CHECKING:
    from ray.tune.experiment.trial import Trial


@dataclasses.dataclass
class _TrialFile:
    """One trial's open `progress.csv`."""

    handle: TextIO
    writer: csv.DictWriter | None
    """None until the header is known (the file's own, or the first result's keys)."""
    continuing: bool
    """The file already held something when it was opened (or rewritten): no header is written."""


class ResumableCSVLoggerCallback(CSVLoggerCallback):
    """`progress.csv` whose rows match its header, hold each iteration once and gain the columns that appear late."""

    def __init__(self) -> None:
        super().__init__()
        self._files: dict[Trial, _TrialFile] = {}  # While the trial runs.
        self._last_logged: dict[Trial, int] = {}  # The last iteration written in this driver session.

    def log_trial_result(self, iteration: int, trial: Trial, result: dict[str, Any]) -> None:
        path = Path(trial.local_path, tables.PROGRESS_FILE)
        out = self._files.get(trial) or self._open(trial, path)
        current = result.get(tables.ITERATION)
        last = self._last_logged.get(trial)
        if last is None and out.continuing:  # Continuing a file an earlier session wrote.
            last = tables.last_iteration(path)
        if current is not None and last is not None and int(current) <= last and tables.read_table(path)[0]:
            # Restarted from an older checkpoint: the replayed iterations' rows go first.
            out = self._rewrite(trial, path, lambda: tables.drop_replayed(path, int(current)))
        if out.writer is None and out.continuing:
            header, _ = tables.read_table(path)
            if header:
                out.writer = csv.DictWriter(out.handle, header, restval="")
        flat = flatten_dict({key: value for key, value in result.items() if key != "config"}, delimiter="/")
        if out.writer is None:
            out.writer = csv.DictWriter(out.handle, list(flat), restval="")
            if not out.continuing:
                out.writer.writeheader()
        else:
            out = self._widen_header(trial, path, out, flat)
        columns = set(out.writer.fieldnames)
        out.writer.writerow({key: value for key, value in flat.items() if key in columns})
        out.handle.flush()
        if current is not None:
            self._last_logged[trial] = int(current)

    def log_trial_end(self, trial: Trial, failed: bool = False) -> None:
        out = self._files.pop(trial, None)
        if out is not None:
            out.handle.close()

    def _open(self, trial: Trial, path: Path) -> _TrialFile:
        """Open the trial's file for appending, first fetching a resumed trial's earlier rows from the storage."""
        trial.init_local_path()
        restore_trial_file(self, trial, tables.PROGRESS_FILE)
        out = _TrialFile(path.open("at"), None, path.exists() and path.stat().st_size > 0)
        self._files[trial] = out
        return out

    def _widen_header(self, trial: Trial, path: Path, out: _TrialFile, flat: dict[str, Any]) -> _TrialFile:
        """Rewrite the file with the new keys of `flat` appended to its header."""
        new_keys = [key for key in flat if key not in out.writer.fieldnames]
        if not new_keys:
            return out
        out.handle.flush()
        header = list(out.writer.fieldnames) + new_keys

        def widen() -> list[str]:
            tables.write_table(path, header, tables.read_table(path)[1])
            return header

        return self._rewrite(trial, path, widen)

    def _rewrite(self, trial: Trial, path: Path, rewrite: Callable[[], list[str]]) -> _TrialFile:
        """Close the trial's file, let `rewrite()` replace it (returning the header), then append under that header."""
        self._files[trial].handle.close()
        header = rewrite()
        handle = path.open("at")
        out = _TrialFile(handle, csv.DictWriter(handle, header, restval=""), continuing=True)
        self._files[trial] = out
        return out
