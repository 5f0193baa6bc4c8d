"""The suite's time factor: every wall-clock limit of the suite is its idle-machine value times `time_scale()`.

The limits (a subprocess's timeout, a wait's deadline, pytest-timeout's per-test limit) were set on
this project's idle 2-core machine. On a slower or busier machine the same work takes longer, so
each limit is scaled by one factor, and a slow machine makes the suite slower, never red:

- `RL_TP_TEST_TIME_SCALE` (a number >= 1), if set, is the factor;
- otherwise it is measured once, at the start of the session (`tests/conftest.py`): two processes run
  the same fixed pure-Python and numpy workload at the same time (the suite keeps two cores busy:
  two pytest-xdist workers, 2-CPU Ray sessions), and the factor is the slower one's wall time over
  `REFERENCE_S`, the same workload's time on the idle reference machine, and at least 1. It takes in
  both a slower CPU and other work competing for the cores, as the suite will see it. The measured
  value is put in `RL_TP_TEST_TIME_SCALE`, so that the xdist workers (and any subprocess) use the
  same factor as the session's header shows.

The factor is an unniced process's share of the cores, and the suite's work runs in Ray's worker
processes, which Ray starts at niceness +15 (`RayConfig::worker_niceness`): beside two unniced busy
loops they got a fifteenth of what the calibration did, and the suite stopped on its limits. So the
suite starts them at its own niceness (`RAY_WORKER_NICENESS`, set by `tests/conftest.py`).

`scaled(seconds)` is a limit; the helpers in `tests/waiting.py`, `tests/study_files.py` and
`tests/benchmark_runs.py` scale the limits they are given, so a caller passes idle-machine seconds.
"""

import functools
import math
import os
import subprocess
import sys
import time

ENV = "RL_TP_TEST_TIME_SCALE"

RAY_WORKER_NICENESS = {"RAY_worker_niceness": "0"}
"""Ray's workers at the niceness of the process that starts Ray (Ray adds its `worker_niceness`, 15 by
default, to it), so that the calibration's unniced processes and the suite's workers compete alike."""

REFERENCE_S = 0.27
"""The workload's time on the idle reference machine (this project's 2-core machine, 2026-12-23): the
least CPU time of the slower of two concurrent runs, over 20 calibrations (0.277 s; 0.178 s for two
thirds of the workload in another 20), which is its wall time when nothing competes for the cores.
The machine was busy then (wall times 1.1-2.1 s), so its CPU time, not its wall time, is the reference."""

PROCESSES = 2
"""Concurrent runs: the suite keeps two cores busy, so one free core is not "idle" for it."""

_WORKLOAD = r"""
import sys, time
import numpy as np

start_at = float(sys.argv[1])
rng = np.random.default_rng(0)
a = rng.standard_normal((48, 48))
while time.time() < start_at:  # Start together with the other run.
    time.sleep(0.005)
wall, cpu = time.perf_counter(), time.process_time()
total = 0
for i in range(450_000):  # Pure Python: the suite's start-ups (imports) are mostly this.
    key = str(i % 977)
    total += len(key) + (i * 31) % 7
table = {}
for i in range(90_000):
    table.setdefault(i % 1009, []).append(i)
for _ in range(2_250):  # Small numpy operations, as the tests' own arithmetic.
    a = np.tanh(a @ a.T * 1e-3 + 0.01)
print(time.perf_counter() - wall, time.process_time() - cpu, total + len(table) + int(a.sum() > 0))
"""


def calibrate() -> tuple[float, float]:
    """Run the workload in `PROCESSES` concurrent processes: (the slowest wall time, the largest CPU time), in s."""
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    start_at = time.time() + 0.5  # Time enough for both to start and import numpy before they begin.
    runs = [
        subprocess.Popen([sys.executable, "-c", _WORKLOAD, repr(start_at)], stdout=subprocess.PIPE, text=True, env=env)
        for _ in range(PROCESSES)
    ]
    times = [tuple(map(float, run.communicate(timeout=300)[0].split()[:2])) for run in runs]
    return max(wall for wall, _ in times), max(cpu for _, cpu in times)


def parse(value: str) -> float:
    """The factor `RL_TP_TEST_TIME_SCALE` gives; ValueError unless it is a number >= 1."""
    try:
        factor = float(value)
    except ValueError:
        factor = math.nan
    if not (math.isfinite(factor) and factor >= 1):
        raise ValueError(f"{ENV} must be a number >= 1 (a factor for the suite's time limits), got {value!r}")
    return factor


@functools.cache
def measure() -> tuple[float, str]:
    """(the factor, where it came from): `RL_TP_TEST_TIME_SCALE` if set, else a calibration run now (once)."""
    if os.environ.get(ENV, "").strip():
        return parse(os.environ[ENV]), f"from {ENV}"
    wall, cpu = calibrate()
    factor = round(max(1.0, wall / REFERENCE_S), 2)
    how = (
        f"measured: {PROCESSES} concurrent calibration runs took {wall:.2f} s (CPU {cpu:.2f} s), "
        f"{REFERENCE_S:.2f} s on the idle reference machine; set {ENV} to choose it"
    )
    return factor, how


def time_scale() -> float:
    """The factor (>= 1) for every wall-clock limit of the suite."""
    return measure()[0]


def scaled(seconds: float) -> float:
    """`seconds` (a limit on the idle reference machine) on this machine: times `time_scale()`."""
    return seconds * time_scale()


def scaled_timeout_mark(mark):
    """A `pytest.mark.timeout` (its `Mark`) with its limit scaled, its other arguments as they were."""
    import pytest

    args, kwargs = list(mark.args), dict(mark.kwargs)
    if args:
        args[0] = scaled(float(args[0])) if args[0] is not None else None
    elif kwargs.get("timeout") is not None:
        kwargs["timeout"] = scaled(float(kwargs["timeout"]))
    return pytest.mark.timeout(*args, **kwargs)
