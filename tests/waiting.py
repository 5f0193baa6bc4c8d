"""Every wait of the suite: poll until a deadline, retrying what is only not ready *yet*.

On a loaded machine a server may not listen yet (connection refused), a request
may time out, a file may not be written yet or be half-written (a JSON decode
error). `wait_until` retries those until its deadline; when the deadline passes
it fails with what it waited for, how long, the last value and the last error,
instead of a bare traceback from the first refused connection.

Every limit here is in seconds on the idle reference machine and is scaled by the suite's time
factor (`tests/timescale.py`): pass `Deadline(240)`, `wait_until(..., 20, ...)`, never a value
already scaled.
"""

import json
import subprocess
import sys
import time
import urllib.error
from collections.abc import Callable
from typing import Any

from tests.timescale import scaled

TRANSIENT: tuple[type[BaseException], ...] = (
    ConnectionError,  # refused, reset, aborted
    urllib.error.URLError,  # wraps a refused connection; also HTTP errors while a server starts
    TimeoutError,  # socket.timeout is TimeoutError
    FileNotFoundError,  # not written yet, or replaced while read
    json.JSONDecodeError,  # half-written
)
"""Errors that mean "not ready yet" for every wait."""


def ray_transient() -> tuple[type[BaseException], ...]:
    """Ray's not-ready-yet errors (a `ray.get` timeout, an actor that is restarting)."""
    from ray.exceptions import ActorUnavailableError, GetTimeoutError

    return (GetTimeoutError, ActorUnavailableError)


ACTOR_START_S = 240
"""Budget for waiting on something that needs a fresh Ray actor (a restarted EnvRunner, the TP
tracker): a new process that imports RLlib takes tens of seconds on a busy 2-core machine (in
idle-machine seconds, as every limit here: `Deadline` scales it)."""


class Deadline:
    """One time budget shared by several waits (`wait_until(..., deadline, ...)`).

    `seconds` is the budget on the idle reference machine; `self.seconds` is that times the suite's
    time factor (`tests.timescale.scaled`), the budget on this machine.
    """

    def __init__(self, seconds: float) -> None:
        self.seconds = scaled(seconds)
        self.end = time.monotonic() + self.seconds

    def remaining(self) -> float:
        """Seconds left on this machine (already scaled: not a value to pass as a new limit)."""
        return max(0.0, self.end - time.monotonic())

    def at_most(self, seconds: float) -> "Deadline":
        """This deadline, or `seconds` (idle-machine seconds, scaled) from now if that comes first."""
        sooner = Deadline(seconds)
        if sooner.end > self.end:
            sooner.seconds, sooner.end = self.remaining(), self.end
        return sooner


class WaitTimeout(AssertionError):
    """A wait ran past its deadline (an AssertionError, so pytest reports it as a failure)."""


def train_until(algo, done: Callable[[list], bool], seconds: float = ACTOR_START_S) -> list:
    """Train `algo` once, then again until `done(results)` or `seconds` (scaled) pass; the results, in order.

    For what arrives with training (a restarted worker's updates, the TP tracker's first
    episodes). Reaching the deadline is not a failure by itself: the caller's assertions on the
    results say what was missing. `done` must read a missing key as "not yet" (`metric`): on a
    loaded machine an iteration may apply no update, and until the first one a result has no
    `learners` key at all.
    """
    deadline = Deadline(seconds)
    results = [algo.train()]
    while not done(results) and deadline.remaining() > 0:
        results.append(algo.train())
    return results


def metric(result: dict[str, Any], path: str, default: Any = None) -> Any:
    """The value at `path` ("learners/default_policy/tp_loss", as Tune names it) in `result`, or `default`.

    For `train_until` predicates: a key an iteration did not report (yet) is `default`, not a KeyError.
    """
    value: Any = result
    for key in path.split("/"):
        if not isinstance(value, dict) or key not in value:
            return default
        value = value[key]
    return value


def wait_until(
    predicate: Callable[[], Any],
    deadline: float | Deadline,
    what: str,
    *,
    interval_s: float = 0.2,
    transient: tuple[type[BaseException], ...] = (),
    process: subprocess.Popen | None = None,
    required: bool = True,
) -> Any:
    """Call `predicate` until it returns something truthy and return that.

    Errors in `TRANSIENT` (and `transient`) count as "not yet". `process`: stop
    waiting when that process exits. A number `deadline` is idle-machine seconds
    (scaled, as `Deadline`'s). At the deadline (or the exit) a required
    wait raises `WaitTimeout` naming `what`; otherwise it returns None and says
    on stderr what it gave up on (the test's own assertions then decide).
    """
    budget = deadline if isinstance(deadline, Deadline) else Deadline(deadline)
    retry = TRANSIENT + tuple(transient)
    last_value: Any = None
    last_error: BaseException | None = None
    while True:
        try:
            last_value = predicate()
            if last_value:
                return last_value
        except retry as error:
            last_error = error
        exited = process is not None and process.poll() is not None
        if exited or budget.remaining() <= 0:
            reason = f"the process exited (status {process.returncode})" if exited else f"{budget.seconds:.0f} s passed"
            message = f"gave up waiting for {what}: {reason}; last value {last_value!r}"
            if last_error is not None:
                message += f"; last error {type(last_error).__name__}: {last_error}"
            if required:
                raise WaitTimeout(message)
            print(message, file=sys.stderr)
            return None
        time.sleep(min(interval_s, max(budget.remaining(), 0.01)))


def wait_for_exit(
    process: subprocess.Popen, deadline_s: float, what: str, output: Callable[[], str] = lambda: ""
) -> int:
    """The exit status of `process`; `WaitTimeout` (with the output's tail) if it runs past `deadline_s` (scaled)."""
    limit = scaled(deadline_s)
    try:
        return process.wait(timeout=limit)
    except subprocess.TimeoutExpired:
        raise WaitTimeout(f"{what} did not exit within {limit:.0f} s; last output:\n{output()[-3000:]}") from None
