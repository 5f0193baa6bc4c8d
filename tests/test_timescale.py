"""The suite's time factor (`tests/timescale.py`): RL_TP_TEST_TIME_SCALE wins, the factor is >= 1, limits multiply."""

import os
import subprocess
import sys

import pytest
import ray

from tests import timescale
from tests.waiting import Deadline, WaitTimeout, wait_for_exit


@pytest.fixture
def factor(monkeypatch):
    """Set RL_TP_TEST_TIME_SCALE (or remove it) for one test: `factor("2.5")`; the session's comes back after."""

    def use(value):
        if value is None:
            monkeypatch.delenv(timescale.ENV, raising=False)
        else:
            monkeypatch.setenv(timescale.ENV, value)
        timescale.measure.cache_clear()

    yield use
    timescale.measure.cache_clear()  # Before monkeypatch restores the session's value, which is then read again.


def test_the_variable_wins_and_every_helper_multiplies_by_it(factor):
    factor("2.5")
    assert timescale.time_scale() == 2.5
    assert timescale.measure()[1] == f"from {timescale.ENV}"
    assert timescale.scaled(10) == 25
    assert Deadline(10).seconds == 25
    assert Deadline(100).at_most(10).seconds == 25  # The sooner one, scaled.
    assert Deadline(10).at_most(100).seconds == pytest.approx(25, abs=1)  # This one, not a second scaling.
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        with pytest.raises(WaitTimeout, match="did not exit within 1 s"):  # 0.4 s times 2.5
            wait_for_exit(sleeper, 0.4, "the sleeper")
    finally:
        sleeper.kill()
        sleeper.wait()


@pytest.mark.parametrize("value", ["0.5", "0", "-2", "fast", "nan", "inf"])
def test_a_factor_below_one_or_not_a_number_is_refused(factor, value):
    factor(value)
    with pytest.raises(ValueError, match=f"{timescale.ENV} must be a number >= 1"):
        timescale.time_scale()


def test_the_measured_factor_is_the_calibration_time_over_the_reference_and_at_least_one(factor, monkeypatch):
    factor(None)
    monkeypatch.setattr(timescale, "calibrate", lambda: (timescale.REFERENCE_S / 4, 0.05))  # A faster machine.
    assert timescale.time_scale() == 1.0
    timescale.measure.cache_clear()
    monkeypatch.setattr(timescale, "calibrate", lambda: (timescale.REFERENCE_S * 3, 0.3))  # A busy one.
    assert timescale.time_scale() == 3.0
    assert timescale.measure()[1].startswith("measured: 2 concurrent calibration runs took")


def test_a_real_calibration_gives_a_factor_of_at_least_one(factor):
    factor(None)
    wall, cpu = timescale.calibrate()
    assert wall > 0 and cpu > 0
    timescale.measure.cache_clear()
    assert timescale.time_scale() >= 1.0


def test_a_timeout_mark_is_scaled_and_keeps_its_other_arguments(factor):
    factor("3")
    assert timescale.scaled_timeout_mark(pytest.mark.timeout(30, "thread").mark).args == (90.0, "thread")
    mark = timescale.scaled_timeout_mark(pytest.mark.timeout(timeout=20, func_only=True).mark)
    assert mark.mark.kwargs == {"timeout": 60.0, "func_only": True}


def test_the_session_scales_pytest_timeouts_global_limit(request):
    config = request.config
    if not config.pluginmanager.hasplugin("timeout"):
        pytest.skip("pytest-timeout is not active")
    if any(arg.startswith("--timeout") for arg in config.invocation_params.args) or "PYTEST_TIMEOUT" in os.environ:
        pytest.skip("the limit is given on the command line or in PYTEST_TIMEOUT, not only in pyproject.toml")
    assert config.option.timeout == pytest.approx(float(config.getini("timeout")) * timescale.time_scale())


SCALING_HELPERS = {"run_cli", "run_runner", "run_quick", "fresh_shell", "ray_cli", "timeout"}
"""What scales the `timeout` it is given (idle-machine seconds): these helpers, `pytest.mark.timeout` (the
conftest) and `CliProcess.wait` (`cli`, `runner`). `tests/timescale.py`'s own calibration is not scaled."""


def test_no_timeout_in_the_suite_is_a_bare_number_outside_the_scaling_helpers():
    import ast
    from pathlib import Path

    bare = []
    for path in sorted(Path(__file__).parent.rglob("*.py")):
        if path.name == "timescale.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.Call):
                continue
            func = node.func
            name = func.id if isinstance(func, ast.Name) else getattr(func, "attr", "")
            receiver = getattr(func, "value", None)
            if name in SCALING_HELPERS or (name == "wait" and getattr(receiver, "id", "") in {"cli", "runner"}):
                continue
            for keyword in node.keywords:
                value = keyword.value
                if keyword.arg == "timeout" and isinstance(value, ast.Constant) and value.value:
                    bare.append(f"{path.relative_to(Path(__file__).parents[1])}:{node.lineno}: timeout={value.value}")
    assert not bare, "write scaled(SECONDS) (tests/timescale.py):\n" + "\n".join(bare)


def test_ray_workers_run_at_the_suites_niceness(ray_session):
    """Ray nices its workers by 15 unless told otherwise; the suite's factor measures unniced processes."""
    assert os.environ.items() >= timescale.RAY_WORKER_NICENESS.items()

    @ray.remote
    def niceness() -> int:
        return os.nice(0)

    assert ray.get(niceness.remote(), timeout=timescale.scaled(120)) == os.nice(0)
