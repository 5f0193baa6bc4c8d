"""Ray Tune internals rl_tp needs and Tune has no public API for (see `rl_tp._seams`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ray.tune.experiment.trial import Trial
    from ray.tune.logger import LoggerCallback


def restore_trial_file(callback: LoggerCallback, trial: Trial, file_name: str) -> None:
    """Copy a resumed trial's `file_name` from the run's storage into its (fresh) local folder.

    Tune's own `CSVLoggerCallback` does this for `progress.csv` before it
    appends, so a trial resumed in a new driver session continues its file
    rather than starting a second one in the storage. Public API: none
    (`LoggerCallback._restore_from_remote`); a no-op for a trial without a checkpoint.
    """
    callback._restore_from_remote(file_name, trial)
