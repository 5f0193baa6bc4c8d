"""Helpers for fault tests that drive the real study runner in a subprocess."""

import os
import subprocess
import sys
from pathlib import Path

from tests.study_files import read_csv

REPO = Path(__file__).resolve().parents[2]


def runner_env() -> dict:
    """The runner's environment: the repo root on PYTHONPATH, so Ray workers can import `tests`."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
    env.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    return env


def runner_command(*argv) -> list:
    """`python -m rl_tp.tune ARGV...` with the test envs registered (see launch.py)."""
    return [sys.executable, "-u", "-m", "tests.reliability.launch", *map(str, argv)]


def run_runner(*argv, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run(runner_command(*argv), cwd=REPO, env=runner_env(), capture_output=True, text=True, timeout=timeout)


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
