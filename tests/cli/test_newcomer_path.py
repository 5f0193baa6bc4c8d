"""The newcomer's path on the suite's tiny quickstart study: run, paste the printed next command, analyse,
execute the notebook with `make notebook`, evaluate the latest checkpoint, with a quiet console.

The run is the session's shared tiny study (`quickstart_study` in tests/conftest.py, run through the
real CLI); everything below reuses it, so this module adds only the analysis, the notebook and one
evaluation episode to the suite's time.
"""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from tests.timescale import RAY_WORKER_NICENESS, scaled

REPO = Path(__file__).resolve().parents[2]
RL_TP = Path(sys.executable).parent / "rl-tp"
NOISE = [
    "on the new API stack",
    "RLModule(config=",
    "Install gputil",
    "core_worker.cc",
    "You are trying to log an invalid value",
    "Trainable.setup took",
]
"""Known-harmless Ray/RLlib lines the console of a run must not show (issue 14)."""


def fresh_shell(command: str, cwd: Path, timeout: int = 300) -> subprocess.CompletedProcess:
    """`command` in a new login-less bash with a bare environment: no activated virtualenv, no PYTHONPATH.

    `timeout`: idle-machine seconds, scaled by the suite's time factor (`tests/timescale.py`).
    """
    env = {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root"), "LANG": "C.UTF-8"}
    env.update(RAY_WORKER_NICENESS)  # The suite's, not the newcomer's: its limits assume unniced workers.
    return subprocess.run(
        ["bash", "--noprofile", "--norc", "-c", command],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=scaled(timeout),
    )


@pytest.fixture(scope="module")
def run(quickstart_study):
    process, study_dir = quickstart_study
    assert process.returncode == 0, process.stdout[-3000:] + process.stderr[-3000:]
    return process, study_dir


@pytest.fixture(scope="module")
def analysed(run):
    """The `next:` command the run printed, pasted as is into a fresh shell in the checkout."""
    process, study_dir = run
    commands = [line.split("next: ", 1)[1] for line in process.stdout.splitlines() if line.startswith("next: ")]
    assert len(commands) == 1, process.stdout[-2000:]
    assert shlex.split(commands[0])[:3] == [os.path.relpath(RL_TP, REPO), "analyze", str(study_dir)]
    return commands[0], fresh_shell(commands[0], REPO)


def test_rl_tp_help_lists_the_subcommands():
    result = subprocess.run([str(RL_TP), "--help"], capture_output=True, text=True, timeout=scaled(60))
    assert result.returncode == 0
    for command in ("tune CONFIG", "analyze STUDY", "evaluate PATH", "bench"):
        assert re.search(rf"^  {command}\s", result.stdout, re.M), result.stdout


def test_the_console_of_the_run_is_quiet_and_ends_with_the_summary(run):
    process, study_dir = run
    console = process.stdout + process.stderr
    assert [line for line in console.splitlines() if any(n in line for n in NOISE)] == []
    assert "% done" in console and "ETA" in console
    assert "Summary (final return: mean return of each trial's last 10% of episodes;" in process.stdout
    assert "too few seeds to conclude anything" in process.stdout
    assert (study_dir / "analysis" / "summary.csv").exists()


def test_the_printed_next_command_works_in_a_fresh_shell(analysed, run):
    _, result = analysed
    _, study_dir = run
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert {"learning_curves.png", "tp_diagnostics.png", "summary.csv", "summary.md"} <= {
        p.name for p in (study_dir / "analysis").iterdir()
    }
    assert not [p for p in study_dir.iterdir() if p.name.endswith(".partial")]


def test_make_notebook_executes_the_notebook(analysed, run):
    _, study_dir = run
    # -o: the stamps count as up to date (the suite's virtualenv already has every extra).
    result = fresh_shell(
        f"make -o .venv/.installed -o .venv/.extra-notebook notebook STUDY={shlex.quote(str(study_dir))}",
        REPO,
        timeout=400,
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    import nbformat

    executed = nbformat.read(study_dir / "analysis" / "analysis.ipynb", as_version=4)
    outputs = [o for cell in executed.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    assert any("image/png" in o.get("data", {}) for o in outputs)


def test_evaluate_takes_relative_paths_and_a_study_picks_its_latest_checkpoint(run):
    _, study_dir = run
    result = fresh_shell(f"{RL_TP} evaluate {study_dir.name} --episodes 1", study_dir.parent)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    chosen = Path(re.search(r"^checkpoint: (.+)$", result.stdout, re.M).group(1))
    assert chosen.parent.parent == study_dir and chosen.name.startswith("checkpoint_")
    newest = max(study_dir.glob("*/checkpoint_*/rllib_checkpoint.json"), key=lambda p: p.stat().st_mtime)
    assert chosen == newest.parent
    assert "A3C on CartPole-v1 (greedy)" in result.stdout
    relative = chosen.relative_to(study_dir.parent)  # The pyarrow "URI has empty scheme" crash of issue 14.
    result = fresh_shell(f"{RL_TP} evaluate {shlex.quote(str(relative))} --episodes 1", study_dir.parent)
    assert result.returncode == 0 and "checkpoint:" not in result.stdout, result.stderr[-2000:]


def test_errors_are_one_line(tmp_path):
    for argv in (["analyze", "nothing"], ["evaluate", "nothing"], ["analyze", "."]):
        result = fresh_shell(" ".join([str(RL_TP), *argv]), tmp_path, timeout=120)
        assert result.returncode == 2, result.stderr
        assert result.stderr.count("\n") == 1 and result.stderr.startswith("error: "), result.stderr
    assert not (tmp_path / "analysis").exists()
