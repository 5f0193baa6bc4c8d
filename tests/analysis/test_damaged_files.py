"""Damaged result files: every unreadable row is skipped and counted, one note per trial, and the rest is read.

The files are written by the project's own writers (`EpisodesCsvCallback` for `episodes.csv`,
`ResumableCSVLoggerCallback` for `progress.csv`), then damaged the way a crash, a full disk or a
stray write damages them.
"""

import json
from pathlib import Path

import pytest

from rl_tp.analysis import load_results
from rl_tp.cli import main
from rl_tp.recording.episodes import EpisodeRecord, EpisodesCsvCallback
from rl_tp.recording.progress_csv import ResumableCSVLoggerCallback
from tests.study_files import report_result

ITERATIONS = 6
EPISODES_PER_ITERATION = 3
CUT_SHORT = "(the last cut short: being written, or the file was truncated)"


class TrialFolder:
    """What the two writers use of a Tune `Trial`: its folder, id and name, and no checkpoint (nothing to restore).

    A real `Trial`'s folder lives in a running Ray session; the writers need none, so the tests run without one.
    """

    checkpoint = None

    def __init__(self, folder: Path) -> None:
        self.local_path = str(folder)
        self.trial_id = folder.name

    def init_local_path(self) -> None:
        Path(self.local_path).mkdir(parents=True, exist_ok=True)

    def __str__(self) -> str:
        return Path(self.local_path).name


def write_trial(study_dir: Path, name: str, coeff: float, seed: int) -> Path:
    """A finished trial as a run leaves it: params.json, and episodes.csv and progress.csv from the writers.

    Iteration i reports episodes of return 10 * i + k (k = 0, 1, 2) and a TP loss of 1 / i.
    """
    trial = TrialFolder(study_dir / name)
    trial.init_local_path()
    params = {"algorithm": "A3C", "env": {"id": "CartPole-v1", "config": {}}, "seed": seed, "tp": {"coeff": coeff}}
    (study_dir / name / "params.json").write_text(json.dumps(params))
    episodes, progress = EpisodesCsvCallback(), ResumableCSVLoggerCallback()
    for iteration in range(1, ITERATIONS + 1):
        records = [EpisodeRecord(10.0 * iteration + k, 20 + k, "") for k in range(EPISODES_PER_ITERATION)]
        result = report_result(episodes, trial, iteration, records)
        result["learners"] = {"default_policy": {"tp_loss": 1.0 / iteration}}
        result["hostname"] = "node-1, rack 2"  # A quoted value with a comma is one field.
        progress.log_trial_result(iteration, trial, result)
    progress.log_trial_end(trial)
    return study_dir / name


def insert_line(path: Path, after: int, line: bytes) -> None:
    """Put `line` (and a newline) after the file's `after`-th line (1 is the header)."""
    lines = path.read_bytes().splitlines(keepends=True)
    path.write_bytes(b"".join(lines[:after] + [line + b"\r\n"] + lines[after:]))


def cut_mid_row(path: Path) -> None:
    """Truncate the file in the middle of its last row, as a crash during a write leaves it."""
    data = path.read_bytes()
    last_row = data.rstrip(b"\r\n").rfind(b"\n") + 1
    path.write_bytes(data[: last_row + (len(data) - last_row) // 2])


BASELINE = "A3C_CartPole-v1_00000_0"
TP = "A3C_CartPole-v1_00001_1_seed=0,coeff=0.5000"
"""A trial named with a comma: every row of its episodes.csv quotes the name (files are counted the exact way)."""


@pytest.fixture
def study_dir(tmp_path) -> Path:
    folder = tmp_path / "results" / "damaged"
    write_trial(folder, BASELINE, 0.0, 0)
    write_trial(folder, TP, 0.5, 0)
    return folder


def test_a_cut_progress_csv_and_a_garbage_line_are_one_note_and_the_rest_is_analysed(study_dir, capsys):
    damaged = study_dir / TP
    cut_mid_row(damaged / "progress.csv")
    insert_line(damaged / "episodes.csv", 5, b"\x00\x17garbage \xff\xfe, not a row")

    assert main(["analyze", str(study_dir), "--window", "3", "--resamples", "50", "--calibration-episodes", "0"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == [
        f"note: {damaged.name}: skipped 2 unreadable rows: progress.csv 1 {CUT_SHORT}; episodes.csv 1",
    ]
    assert (study_dir / "analysis" / "summary.md").exists()
    study = load_results(study_dir)
    tp = study.episodes[study.episodes["tp_coeff"] == 0.5]
    assert len(tp) == ITERATIONS * EPISODES_PER_ITERATION  # Every episode written is still there.
    assert tp["episode_return"].tolist() == [10.0 * i + k for i in range(1, ITERATIONS + 1) for k in range(3)]
    iterations = study.iterations[study.iterations["tp_coeff"] == 0.5]
    assert iterations["training_iteration"].tolist() == list(range(1, ITERATIONS))  # The cut last row is gone.
    assert iterations["training_iteration"].dtype.kind == "i"  # What was read is read as written.
    assert iterations["tp_loss"].tolist() == pytest.approx([1.0 / i for i in range(1, ITERATIONS)])
    assert "unreadable" in (study_dir / "analysis" / "summary.md").read_text()


def test_undamaged_files_from_the_writers_are_read_whole_without_a_note(study_dir):
    study = load_results(study_dir)
    assert study.problems == []
    assert len(study.episodes) == 2 * ITERATIONS * EPISODES_PER_ITERATION
    assert len(study.iterations) == 2 * ITERATIONS
    assert {study.episodes[c].dtype.kind for c in ("training_iteration", "env_steps", "episode_length")} == {"i"}
    assert study.iterations["training_iteration"].dtype.kind == "i"


@pytest.mark.parametrize(
    "line, where",
    [
        (b"A3C_x,3,300,4.5,12.0,20,,7,7", "too many fields"),
        (b"garbage", "one field"),
        (b"A3C_x,3,300,4.5,twelve,20,", "a return that is not a number"),
        (b"A3C_x,three,300,4.5,12.0,20,", "an iteration that is not a number"),
        (b"\xff\xfe\x00\x01", "undecodable bytes"),
        (b",,,,,,", "empty fields"),
    ],
)
@pytest.mark.parametrize("name", [BASELINE, TP], ids=["plain rows", "quoted rows"])
def test_each_kind_of_unreadable_episode_row_is_counted(study_dir, line, where, name):
    trial = study_dir / name
    insert_line(trial / "episodes.csv", 1, line)  # As the first row pandas keeps an over-long row, cut short.
    insert_line(trial / "episodes.csv", 10, line)
    study = load_results(study_dir)
    assert study.problems == [f"{trial.name}: skipped 2 unreadable rows: episodes.csv 2"], where
    episodes = study.episodes[study.episodes["trial"] == trial.name]
    assert episodes["episode_return"].tolist() == [10.0 * i + k for i in range(1, ITERATIONS + 1) for k in range(3)]


def test_unreadable_iterations_of_a_trial_without_progress_csv_are_counted_in_result_json(study_dir):
    trial = study_dir / BASELINE
    (trial / "progress.csv").unlink()
    lines = [json.dumps({"training_iteration": i, "time_total_s": 1.5 * i}) for i in range(1, 5)]
    (trial / "result.json").write_text("\n".join(lines[:2] + ["{not json", "[1, 2]"] + lines[2:]) + '\n{"training_it')
    study = load_results(study_dir)
    assert study.problems == [f"{trial.name}: skipped 3 unreadable rows: result.json 3 {CUT_SHORT}"]
    assert study.iterations.loc[study.iterations["trial"] == trial.name, "training_iteration"].tolist() == [1, 2, 3, 4]
