"""Shared fixtures: a real local Ray session per test module, and one real tiny study for the suite."""

from pathlib import Path

import pytest
import ray

from tests.study_files import run_cli

REPO = Path(__file__).resolve().parents[1]


def pytest_collection_modifyitems(config, items) -> None:
    """Keep what shares a fixture on one pytest-xdist worker (`make test` runs `-n 2 --dist loadgroup`).

    A module's tests share module-scoped fixtures (a Ray session, a study run once), so each
    module is one group; every test that uses the session-wide quickstart study joins one group,
    so that study runs once, not once per worker. Without xdist the marks change nothing.
    """
    for item in items:
        group = "quickstart_study" if "quickstart_study" in item.fixturenames else item.nodeid.split("::")[0]
        item.add_marker(pytest.mark.xdist_group(group))


@pytest.fixture(scope="module")
def ray_session():
    """A real 2-CPU Ray session, as on the CI machine."""
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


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
        timeout=420,
    )
    return run, storage / "tiny"
