"""Ray Tune internals rl_tp needs and Tune has no public API for (see `rl_tp._seams`)."""

from __future__ import annotations

import signal
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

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


TUNE_SIGNAL_MODULE = "ray.tune.tune"
"""The module whose `_setup_signal_catching` defines Tune's graceful-stop handler."""


def graceful_stop_handler() -> Callable[[int, Any], None] | None:
    """The function with which a running `Tuner.fit()` stops gracefully, or None before Tune installed it.

    Tune's graceful stop (stop the trials, save the experiment state one last time so that every
    unfinished trial resumes) is reachable only through the signal handlers `tune.run` installs:
    on SIGINT (unless `TUNE_DISABLE_SIGINT_HANDLER=1`) and, always, on SIGUSR1, both the same
    function (`ray.tune.tune._setup_signal_catching`). Public API: none; `Stopper.stop_all()`
    marks the trials finished, so a resume would not continue them. The handler stays installed
    after `fit()` returns, where calling it is harmless (it sets an event nothing reads any more).
    """
    handler = signal.getsignal(signal.SIGUSR1) if hasattr(signal, "SIGUSR1") else None
    if callable(handler) and getattr(handler, "__module__", None) == TUNE_SIGNAL_MODULE:
        return handler
    return None
