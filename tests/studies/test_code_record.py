"""STUDY/code.json: what the runner records about the code that ran a study, without Ray.

The real runner's record (a first run and two resumes) is checked in `test_study_run.py`;
these pin the rules: a first run starts a record, a resume adds to it, an unreadable one is
replaced with a note, and a checkout's commit says `+dirty` when its code is not the commit's.
"""

import json
import subprocess

from rl_tp.recording.code_record import (
    CODE_FILE,
    RESULTS_FOLDER,
    TP_COEFF_UNITS,
    checkout_commit,
    read_code_record,
    record_code,
    rl_tp_commit,
)


def test_a_first_run_starts_the_record_and_each_resume_adds_its_run(tmp_path):
    first = record_code(tmp_path, "A3C", "sum", resumed=False)
    assert first == read_code_record(tmp_path)
    assert (first["algorithm"], first["loss_reduction"], first["tp_coeff_units"]) == ("A3C", "sum", TP_COEFF_UNITS)
    # A resume keeps what the study started with (a resumed study's settings are the saved ones).
    record_code(tmp_path, "A3C", "mean", resumed=True)
    record = read_code_record(tmp_path)
    assert record["loss_reduction"] == "sum"
    assert [run["resumed"] for run in record["runs"]] == [False, True]
    assert {run["commit"] for run in record["runs"]} == {rl_tp_commit()}
    assert all(run["started"].endswith("+00:00") for run in record["runs"])


def test_a_new_run_does_not_inherit_a_leftover_record(tmp_path):
    record_code(tmp_path, "A3C", "mean", resumed=False)
    assert len(record_code(tmp_path, "PPO", "mean (RLlib's PPO loss)", resumed=False)["runs"]) == 1
    assert read_code_record(tmp_path)["algorithm"] == "PPO"


def test_an_unreadable_record_is_replaced_with_a_note_and_missing_means_empty(tmp_path):
    assert read_code_record(tmp_path) == {}
    (tmp_path / CODE_FILE).write_text('{"runs": [')  # cut mid-write by an older, non-atomic writer
    assert read_code_record(tmp_path) == {}
    record = record_code(tmp_path, "A3C", "sum", resumed=True)
    assert "unreadable" in record["note"] and len(record["runs"]) == 1
    assert json.loads((tmp_path / CODE_FILE).read_text()) == record


def git(repo, *args):
    return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, check=True).stdout.strip()


def test_a_checkouts_commit_is_dirty_only_outside_the_excluded_folders(tmp_path):
    repo = tmp_path / "repo"
    (repo / "results").mkdir(parents=True)
    git(tmp_path, "init", "-q", str(repo))
    (repo / "code.py").write_text("x = 1\n")
    git(repo, "add", "code.py")
    git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "one")
    head = git(repo, "rev-parse", "HEAD")
    assert checkout_commit(repo / "code.py") == head
    (repo / "results" / "row.json").write_text("{}\n")
    assert checkout_commit(repo, exclude=("results",)) == head
    assert checkout_commit(repo) == f"{head}+dirty"
    (repo / "code.py").write_text("x = 2\n")
    assert checkout_commit(repo, exclude=("results",)) == f"{head}+dirty"
    assert checkout_commit(tmp_path).startswith("unknown (not in a git checkout")


def test_results_written_under_benchmarks_results_leave_the_code_clean(tmp_path):
    # The folder rl_tp_commit() excludes: an evaluation's or a probe's JSON saved there is not a change of the code.
    repo = tmp_path / "repo"
    (repo / RESULTS_FOLDER).mkdir(parents=True)
    git(tmp_path, "init", "-q", str(repo))
    (repo / "code.py").write_text("x = 1\n")
    git(repo, "add", "code.py")
    git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "one")
    head = git(repo, "rev-parse", "HEAD")
    (repo / RESULTS_FOLDER / "evaluate_x.json").write_text("{}\n")
    assert checkout_commit(repo, exclude=(RESULTS_FOLDER,)) == head
    (repo / "benchmarks" / "notes.md").write_text("not a result\n")
    assert checkout_commit(repo, exclude=(RESULTS_FOLDER,)) == f"{head}+dirty"
