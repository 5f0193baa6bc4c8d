"""Helpers for fault tests that drive the real study runner in a subprocess."""

import subprocess
from pathlib import Path

from tests.study_files import REPO, CliProcess, read_csv, run_cli, with_repo_on_path

__all__ = ["REPO", "check_no_gaps_no_duplicates", "run_runner", "start_runner"]

LAUNCH = "tests.reliability.launch"
"""`python -m rl_tp.tune` with the test envs registered (see launch.py)."""


def runner_env() -> dict:
    """The runner's environment: the repo root on PYTHONPATH, so Ray workers can import `tests`."""
    env = with_repo_on_path()
    env.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    return env


def run_runner(*argv, timeout=300) -> subprocess.CompletedProcess:
    return run_cli(*argv, timeout=timeout, module=LAUNCH, env=runner_env())


def start_runner(*argv) -> CliProcess:
    """The runner in the background (a context manager that kills it if it is still running)."""
    return CliProcess(*argv, module=LAUNCH, env=runner_env())


def check_no_gaps_no_duplicates(trial_dir: Path, last_iteration: int = None) -> list:
    """progress.csv has iterations 1..n exactly once; episodes.csv has each iteration's episodes once."""
    progress = read_csv(trial_dir / "progress.csv")
    iterations = [int(r["training_iteration"]) for r in progress]
    assert iterations == list(range(1, len(iterations) + 1)), (trial_dir.name, iterations)
    if last_iteration is not None:
        assert iterations[-1] == last_iteration, (trial_dir.name, iterations)
    episodes = read_csv(trial_dir / "episodes.csv")
    episode_iterations = [int(r["training_iteration"]) for r in episodes]
    assert episode_iterations == sorted(episode_iterations), trial_dir.name
    for row in progress:
        if row.get("env_runners/num_episodes"):
            count = episode_iterations.count(int(row["training_iteration"]))
            assert count == int(float(row["env_runners/num_episodes"])), (trial_dir.name, row["training_iteration"])
    return progress
