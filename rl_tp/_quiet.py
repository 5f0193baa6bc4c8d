"""Known-harmless Ray/RLlib console messages, silenced by message where they are logged.

Only the messages listed here are dropped, each on the logger that emits it
(nothing else from those loggers, and no Python warnings, are touched):

- RLlib's "You are running <Algo> on the new API stack!" (the project only uses the new stack);
- the `RLModule(config=[RLModuleConfig object])` deprecation notice RLlib's own catalogs trigger;
- Tune's "Install gputil for GPU system monitoring." (asked for by no one: `log_sys_usage` is off);
- Tune's "Trainable.setup took N seconds ... consider reuse_actors=True" (the runner never reuses actors);
- Tune's "Stopping criterion 'env_runners/...' not found in result dict!" (a first iteration can end
  before any EnvRunner reported; the criterion appears with the next result);
- Ray Train's per-checkpoint "Checkpoint successfully created at: ..." (INFO).

`install()` runs when `rl_tp` is imported, so every Ray worker that runs
project code (trial actors, EnvRunners, learners) has the filters before it
logs. `quiet_worker_lines()` (driver only, after `ray.init`) drops the
core_worker.cc line Ray prints for every restartable actor built with large
constructor arguments, which RLlib's EnvRunners always are:
"Actor with class name: ... has constructor arguments in the object store and max_restarts > 0".
A real error is untouched: Tune's "Trial task failed" is shortened to one
line that points at the trial's `error.txt`, which keeps the full traceback.

May import: the foundation modules only (`rl_tp._seams.ray_core` for Ray's private loggers).
"""

from __future__ import annotations

import logging
import re
from re import Pattern

from rl_tp._seams.ray_core import CHECKPOINT_LOGGER, DEPRECATION_LOGGER, Printer, wrap_worker_print_handler

HARMLESS: dict[str, list[Pattern]] = {
    "ray.rllib.algorithms.algorithm_config": [re.compile(r"^You are running \S+ on the new API stack")],
    DEPRECATION_LOGGER: [re.compile(r"RLModule\(config=\[RLModuleConfig")],
    "ray.tune.utils.util": [re.compile(r"^Install gputil for GPU system monitoring")],
    "ray.tune.trainable.trainable": [re.compile(r"^Trainable\.setup took ")],
    "ray.tune.experiment.trial": [re.compile(r"^Stopping criterion 'env_runners/[^']+' not found in result dict")],
    CHECKPOINT_LOGGER: [re.compile(r"^Checkpoint successfully created at: ")],
}
"""Logger name -> the messages of it that are dropped."""

WORKER_LINES: list[Pattern] = [
    re.compile(
        r"core_worker\.cc:\d+: Actor with class name: .* has constructor arguments in the object store "
        r"and max_restarts > 0"
    ),
]
"""Lines that Ray workers print to stderr (forwarded to the driver) and the driver drops."""

TRIAL_FAILED = "Trial task failed for trial"
TUNE_CONTROLLER = "ray.tune.execution.tune_controller"


class _DropMessages(logging.Filter):
    def __init__(self, patterns: list[Pattern]) -> None:
        super().__init__()
        self.patterns = patterns

    def filter(self, record: logging.LogRecord) -> bool:
        try:
            message = record.getMessage()
        except Exception:  # A malformed record is not ours to judge.
            return True
        return not any(p.search(message) for p in self.patterns)


def _last_line(error: BaseException) -> str:
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    return lines[-1] if lines else type(error).__name__


class _OneLineTrialError(logging.Filter):
    """Tune's "Trial task failed for trial X" with its traceback -> one line; error.txt keeps the traceback."""

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.msg, str) and record.msg.startswith(TRIAL_FAILED) and record.exc_info:
            error = record.exc_info[1] if isinstance(record.exc_info, tuple) else record.exc_info
            if isinstance(error, BaseException):
                record.msg = (
                    f"{record.getMessage()}: {_last_line(error)} "
                    "(the full traceback is in the trial folder's error.txt)"
                )
                record.args = ()
                record.exc_info = None
                record.exc_text = None
        return True


def _has(logger: logging.Logger, kind: type) -> bool:
    return any(isinstance(f, kind) for f in logger.filters)


def install() -> None:
    """Add the filters to the loggers that emit the messages (idempotent)."""
    for name, patterns in HARMLESS.items():
        logger = logging.getLogger(name)
        if not _has(logger, _DropMessages):
            logger.addFilter(_DropMessages(patterns))
    controller = logging.getLogger(TUNE_CONTROLLER)
    if not _has(controller, _OneLineTrialError):
        controller.addFilter(_OneLineTrialError())


def keep_line(line: str) -> bool:
    return not any(p.search(line) for p in WORKER_LINES)


def quiet_worker_lines() -> bool:
    """Drop `WORKER_LINES` from the worker output Ray forwards to this driver; False if Ray's hook is not there.

    Ray has no public filter for forwarded lines, so the driver's printer is
    wrapped (`rl_tp._seams.ray_core`): every other line is printed exactly as Ray would.
    """

    def quiet(print_batch: Printer) -> Printer:
        def print_kept(data):
            lines = data.get("lines")
            if lines:
                kept = [line for line in lines if keep_line(line)]
                if not kept:
                    return None
                data = {**data, "lines": kept}
            return print_batch(data)

        return print_kept

    return wrap_worker_print_handler(quiet)
