"""Shared fixtures: a real local Ray session per test module, and two real tiny studies for the suite.

Also the suite's time factor (`tests/timescale.py`): set or measured once here, shown in the header,
and applied to pytest-timeout's limits; the helpers scale the rest.
"""

import os
from pathlib import Path

import pytest
import ray
import yaml

from tests import timescale
from tests.study_files import run_cli, write_study

REPO = Path(__file__).resolve().parents[1]


@pytest.hookimpl(tryfirst=True)
def pytest_configure(config) -> None:
    """Fix the time factor for the session and scale pytest-timeout's per-test limit by it.

    tryfirst: before pytest-timeout's own `pytest_configure` reads `--timeout` (its global limit:
    the option, else PYTEST_TIMEOUT, else `timeout` in pyproject.toml), which it then takes as set
    here. The factor goes into the environment, so that the xdist workers, which start later from
    this process, use it instead of measuring their own (each worker scales its own limit once); so
    does the setting that starts Ray's workers unniced (`timescale.RAY_WORKER_NICENESS`), for every
    Ray session a test or a subprocess starts.
    """
    os.environ.update(timescale.RAY_WORKER_NICENESS)
    try:
        factor, _ = timescale.measure()
    except ValueError as error:
        raise pytest.UsageError(str(error)) from None
    os.environ[timescale.ENV] = repr(factor)
    if config.pluginmanager.hasplugin("timeout"):
        from pytest_timeout import get_env_settings

        limit = get_env_settings(config).timeout
        if limit:
            config.option.timeout = limit * factor


def pytest_report_header(config) -> str:
    factor, how = timescale.measure()
    ((name, value),) = timescale.RAY_WORKER_NICENESS.items()
    return (
        f"rl-tp time scale: {factor:g} ({how}); each time limit of the suite is its idle-machine value times it; "
        f"Ray's workers at the suite's niceness ({name}={value})"
    )


def pytest_collection_modifyitems(config, items) -> None:
    """Keep what shares a fixture on one pytest-xdist worker (`make test` runs `-n 2 --dist loadgroup`).

    Also scales each `pytest.mark.timeout` by the time factor (the global limit: `pytest_configure`).

    A module's tests share module-scoped fixtures (a Ray session, a study run once), so each
    module is one group; every test that uses one of the session-wide studies joins that study's
    group, so it runs once, not once per worker. Without xdist the marks change nothing.
    """
    groups = {}
    for item in items:
        mark = item.get_closest_marker("timeout")
        if mark is not None:
            item.add_marker(timescale.scaled_timeout_mark(mark), append=False)  # The closest now.
        shared = [name for name in SESSION_STUDIES if name in item.fixturenames]
        groups[item.nodeid] = shared[0] if shared else item.nodeid.split("::")[0]
        item.add_marker(pytest.mark.xdist_group(groups[item.nodeid]))
    # The slowest groups first (stable: a group's tests keep their order), so that neither worker
    # is left with a minute-long test at the end while the other idles. `make test` passes
    # --no-loadscope-reorder, which keeps this order (xdist would put the largest groups first).
    rank = {group: position for position, group in enumerate(SLOWEST_FIRST)}
    items.sort(key=lambda item: rank.get(groups[item.nodeid], len(rank)))


@pytest.fixture(scope="module")
def ray_session():
    """A real 2-CPU Ray session, as on the CI machine."""
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


SLOWEST_FIRST = [
    "tests/a3c/test_checkpoint_and_faults.py",
    "tests/benchmarks/test_learning_quick.py",
    "tests/studies/test_study_run.py",
    "tests/benchmarks/test_throughput_quick.py",
    "quickstart_study",
    "tests/tp/test_integration.py",
    "tests/a3c/test_learning.py",
    "tests/studies/test_cluster.py",
    "tests/reliability/test_env_runner_faults.py",
    "pommerman_study",
    "tests/reliability/test_trial_failure.py",
    "tests/benchmarks/test_a3c_scaling_quick.py",
]
"""Test groups that take the longest here (`pytest --durations`), slowest first; the rest follow."""

SESSION_STUDIES = ("quickstart_study", "pommerman_study")
"""The session-scoped study fixtures below (each one real run through the CLI, shared across modules)."""

QUICKSTART_ENV_STEPS = 1500
"""Per trial; a step budget (not an iteration count) keeps the study independent of machine load."""


@pytest.fixture(scope="session")
def quickstart_study(tmp_path_factory):
    """One real tiny quickstart study (A3C vs A3C-TP on CartPole, 2 coefficients x 2 seeds) through the CLI.

    Shared by the runner's and the analysis' tests: it is the slowest fixture of the suite.
    Returns the finished process and the study folder.
    """
    storage = tmp_path_factory.mktemp("quickstart") / "results"
    run = run_cli(
        "tune_configs/quickstart.yaml",
        "--storage-path",
        storage,
        "--name",
        "tiny",
        "--set",
        f"stop.env_steps={QUICKSTART_ENV_STEPS}",
        "--set",
        "rllib.reporting.min_time_s_per_iteration=1",
        "--set",
        "checkpoint.frequency=1",
        "--no-dashboard",  # The dashboard's own tests are test_study_run.py's; here it would cost CPU-seconds only.
        timeout=420,
    )
    return run, storage / "tiny"


POMMERMAN_STEPS_PER_ITERATION = 700
POMMERMAN_ENV_CONFIG = {"opponent": "static", "board_size": 6, "num_rigid": 4, "num_wood": 4, "num_items": 2}


@pytest.fixture(scope="session")
def pommerman_study(tmp_path_factory):
    """One real A3C-TP (lambda 0.5) trial on Mini Pommerman vs Static, 6x6 board, through the CLI.

    Three iterations of at least 700 env steps (a step budget, not a time: on a loaded machine 2 s
    held only 9 games) with one EnvRunner and a checkpoint every iteration: enough games (about 25
    steps each) for the outcome tests and checkpoints for `rl-tp evaluate`. Returns the finished
    process and the study folder.
    """
    folder = tmp_path_factory.mktemp("pommerman_study")
    settings = {
        "name": "pommerman",
        "algorithm": "A3C",
        "env": {"id": "rl_tp/MiniPommerman-v0", "config": POMMERMAN_ENV_CONFIG},
        "network": "paper_pommerman",
        "tp": {"coeff": 0.5},
        "seeds": [0],
        "stop": {"iterations": 3},
        "resources": {"env_runners": 1, "cpus_per_trial": 1},
        "checkpoint": {"frequency": 1},
        "rllib": {
            "training": {"t_max": 20},
            "reporting": {
                "min_time_s_per_iteration": 0,
                "min_sample_timesteps_per_iteration": POMMERMAN_STEPS_PER_ITERATION,
            },
        },
    }
    path = write_study(folder, yaml.safe_dump(settings, sort_keys=False))
    # 540 s: under pytest-timeout's 600 s.
    run = run_cli(path, "--storage-path", folder / "results", "--no-dashboard", timeout=540)
    return run, folder / "results" / "pommerman"
