"""Every benchmark row names the code it measured: `benchlib`'s commit of the checkout `rl_tp` comes from.

A row that says nothing about its code is read as today's (issue 23, item 4). These tests
build small git checkouts in a temporary folder, so the commit, the `+dirty` mark and a
comparison run's two commits are known exactly.
"""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"
_spec = importlib.util.spec_from_file_location("benchlib", BENCHMARKS / "benchlib.py")
benchlib = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(benchlib)


def git(folder: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(folder), *args], capture_output=True, text=True, check=True).stdout.strip()


def make_checkout(folder: Path) -> str:
    """A git checkout with one committed `rl_tp/__init__.py`; returns its commit."""
    (folder / "rl_tp").mkdir(parents=True)
    (folder / "rl_tp" / "__init__.py").write_text("")
    git(folder, "init", "-q")
    git(folder, "add", ".")
    git(folder, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "code")
    return git(folder, "rev-parse", "HEAD")


def test_a_clean_checkout_gives_its_commit_and_a_changed_one_is_marked_dirty(tmp_path):
    head = make_checkout(tmp_path / "repo")
    repo = tmp_path / "repo"
    assert benchlib.checkout_commit(repo / "rl_tp" / "__init__.py") == head
    # Rows being saved under benchmarks/results/ are output, not the code measured.
    (repo / "benchmarks" / "results").mkdir(parents=True)
    (repo / "benchmarks" / "results" / "new.jsonl").write_text("{}\n")
    assert benchlib.checkout_commit(repo / "rl_tp") == head
    # A new module anywhere else, or an edit of a committed file, is code that is not the commit.
    (repo / "rl_tp" / "extra.py").write_text("")
    assert benchlib.checkout_commit(repo / "rl_tp") == f"{head}+dirty"
    (repo / "rl_tp" / "extra.py").unlink()
    (repo / "rl_tp" / "__init__.py").write_text("X = 1\n")
    assert benchlib.checkout_commit(repo / "rl_tp") == f"{head}+dirty"


def test_outside_a_git_checkout_the_commit_says_so(tmp_path):
    assert benchlib.checkout_commit(tmp_path) == f"unknown (not in a git checkout: {tmp_path})"


@pytest.mark.parametrize("label", [None, "older code, for comparison"])
def test_a_row_measured_with_another_checkouts_rl_tp_names_both_commits(tmp_path, label):
    """As a comparison run does it: another checkout's `rl_tp` first on PYTHONPATH, this checkout's script."""
    other = make_checkout(tmp_path / "other")
    here = benchlib.checkout_commit(BENCHMARKS)
    emit_one_row = (
        f"import sys; sys.path.insert(0, {str(BENCHMARKS)!r}); import benchlib; "
        f"benchlib.begin_run({label!r}); benchlib.emit('probe', {{}}, {{'x': 1.0}}, {{}})"
    )
    out = subprocess.run(
        [sys.executable, "-c", emit_one_row],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,  # `python -c` puts the current folder first on the path, as a script puts its own.
        env={**os.environ, "PYTHONPATH": str(tmp_path / "other")},
    ).stdout
    (row,) = [json.loads(line) for line in out.splitlines()]
    assert row["commit"] == other
    assert row["benchmark_commit"].split("+")[0] == here.split("+")[0] == git(BENCHMARKS, "rev-parse", "HEAD")
    assert row.get("label") == label
    assert set(row) == {"benchmark", "config", "figures", "machine", "versions", "commit", "benchmark_commit"} | (
        {"label"} if label else set()
    )


def test_the_share_of_cpu_time_the_hypervisor_took_between_two_readings():
    assert benchlib.steal_share((100, 1_000), (400, 2_000)) == pytest.approx(0.3)
    assert benchlib.steal_share((100, 1_000), (100, 3_000)) == 0.0
    # No reading, or no time between two: no share.
    assert benchlib.steal_share(None, (400, 2_000)) is None
    assert benchlib.steal_share((100, 1_000), (100, 1_000)) is None


@pytest.mark.skipif(not Path("/proc/stat").is_file(), reason="the CPU's tick counts come from Linux's /proc/stat")
def test_a_measurement_in_a_fresh_process_says_how_much_cpu_was_stolen_meanwhile(tmp_path):
    stolen, total = benchlib.cpu_ticks()
    assert 0 <= stolen <= total and total > 0
    script = tmp_path / "measure.py"
    script.write_text(
        "import json, sys, time\n"
        "time.sleep(0.1)\n"
        "print('warming up')\n"
        "print(json.dumps({'x': json.loads(sys.argv[2])['n']}))\n"
    )
    figures = benchlib.figures_in_fresh_process(str(script), {"n": 3.0}, timeout_s=60)
    assert figures["x"] == 3.0 and set(figures) == {"x", "cpu_steal_share"}
    assert 0 <= figures["cpu_steal_share"] <= 1
