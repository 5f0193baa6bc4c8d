"""Helpers for fault tests that drive the real study runner in a subprocess."""

import subprocess

from tests.study_files import REPO, run_cli, with_repo_on_path

__all__ = ["REPO", "run_runner"]

LAUNCH = "tests.reliability.launch"
"""`python -m rl_tp.tune` with the test envs registered (see launch.py)."""


def runner_env() -> dict:
    """The runner's environment: the repo root on PYTHONPATH, so Ray workers can import `tests`."""
    env = with_repo_on_path()
    env.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    return env


def run_runner(*argv, timeout=300) -> subprocess.CompletedProcess:
    """The runner to the end, without the dashboard (not what these tests look at)."""
    return run_cli(*argv, "--no-dashboard", timeout=timeout, module=LAUNCH, env=runner_env())
