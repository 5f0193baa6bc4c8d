"""The `outcome` column of episodes.csv: who won each Mini Pommerman game, from the final step's info.

Checked on A3C's lean sampler and on RLlib's own sampler (both in-process, on a
tiny board), on old episodes.csv files without the column (they are brought up
to date and keep their rows), and on the suite's real short A3C-TP study through the CLI (tests/conftest.py),
whose outcomes must agree with the returns: a win pays +1, a loss -1, a tie 0
(both died) or -1 (the step limit).
"""

import csv
import json
from pathlib import Path

import pytest

from rl_tp.algorithms import A3CConfig
from rl_tp.algorithms.a3c.env_runner import A3CEnvRunner
from rl_tp.analysis import load_results
from rl_tp.analysis.report import WIN_RATE_PNG, write_report
from rl_tp.envs import POMMERMAN_ENV_ID
from rl_tp.models import apply_network_preset
from rl_tp.recording.episodes import BUFFER_ATTR, EpisodeRecord, EpisodeRecorder, EpisodesCsvCallback
from rl_tp.recording.outcomes import OUTCOMES, episode_outcome
from rl_tp.recording.tables import EPISODE_COLUMNS, conform_columns, read_table
from tests.study_files import read_csv, report_result, stub_trial, trial_dirs

TINY_BOARD = {"opponent": "static", "board_size": 6, "num_rigid": 4, "num_wood": 4, "num_items": 2}
RETURNS = {"win": {1.0}, "loss": {-1.0}, "tie": {0.0, -1.0}}
OLD_HEADER = list(EPISODE_COLUMNS[:-1])


def test_the_outcome_is_read_from_the_final_info_alone():
    assert episode_outcome({"learner_id": 1, "winners": [1], "result": 0, "step_count": 40}) == "win"
    assert episode_outcome({"learner_id": 0, "winners": [1], "result": 0, "step_count": 40}) == "loss"
    assert episode_outcome({"learner_id": 0, "result": 2, "step_count": 800}) == "tie"  # step limit: no winners
    assert episode_outcome({"learner_id": 0, "step_count": 12}) == ""  # a game still running says nothing
    assert episode_outcome({}) == "" and episode_outcome(None) == ""  # CartPole, or no info at all


def _worker(num_envs: int) -> A3CEnvRunner:
    config = (
        A3CConfig()
        .environment(POMMERMAN_ENV_ID, env_config=TINY_BOARD)
        .env_runners(num_envs_per_env_runner=num_envs)
        .training(t_max=20)
        .callbacks(EpisodeRecorder)
        .debugging(seed=0)
    )
    return A3CEnvRunner(config=apply_network_preset(config, "paper_pommerman"), worker_index=1, num_workers=1)


def _check_against_returns(records):
    for record in records:
        assert record.outcome in OUTCOMES and record.episode_return in RETURNS[record.outcome], record


def test_the_lean_sampler_records_who_won_each_game():
    worker = _worker(num_envs=2)
    finished = []
    for _ in range(100):
        chunks, _ = worker.sample_rollout()
        for chunk in chunks:
            infos = chunk.get_infos()
            # Only an ended episode's last step carries its (real) info: no per-step infos are kept.
            assert all(info == {} for info in infos[:-1])
            assert ("result" in infos[-1]) == chunk.is_done, infos[-1]
            finished += [chunk] if chunk.is_done else []
        records = getattr(worker, BUFFER_ATTR, [])
        if {"win", "loss"} <= {r.outcome for r in records}:
            break
    assert {"win", "loss"} <= {r.outcome for r in records}, records
    assert len(records) == len(finished)
    _check_against_returns(records)
    worker.sample_and_compute_gradients()  # The learner connector takes chunks whose last info is filled.


def test_rllibs_own_sampler_records_who_won_each_game():
    worker = _worker(num_envs=1)
    worker.sample(num_episodes=8)  # RLlib's SingleAgentEnvRunner.sample, which keeps every step's info
    records = getattr(worker, BUFFER_ATTR)
    assert len(records) == 8
    _check_against_returns(records)


@pytest.fixture
def trial(ray_session, tmp_path):
    return stub_trial(tmp_path, "A3C")


def _write_old_file(path, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(OLD_HEADER)
        writer.writerows(rows)


def test_an_old_episodes_file_is_brought_up_to_date_and_resumes(trial):
    path = Path(trial.local_path) / "episodes.csv"
    _write_old_file(path, [["A3C_trial", 1, 100, 1.5, -1.0, 30], ["A3C_trial", 2, 200, 3.0, 1.0, 40]])
    callback = EpisodesCsvCallback()  # a driver of this version resuming a study of an older one
    report_result(callback, trial, 3, [EpisodeRecord(1.0, 25, "win")])
    report_result(callback, trial, 2, [EpisodeRecord(-1.0, 800, "tie")])  # replayed from the checkpoint of iteration 1
    header, rows = read_table(path)
    assert header == list(EPISODE_COLUMNS)
    assert rows[0] == ["A3C_trial", "1", "100", "1.5", "-1.0", "30", ""]
    assert len(rows) == 2 and rows[1][1:] == ["2", "200", "3.0", "-1.0", "800", "tie"]


def test_conform_columns_moves_values_by_name_and_leaves_a_current_file_alone(tmp_path):
    path = tmp_path / "episodes.csv"
    _write_old_file(path, [["t", 1, 100, 1.5, -1.0, 30]])
    conform_columns(path, EPISODE_COLUMNS)
    assert read_table(path) == (list(EPISODE_COLUMNS), [["t", "1", "100", "1.5", "-1.0", "30", ""]])
    before = path.stat().st_mtime_ns
    conform_columns(path, EPISODE_COLUMNS)
    assert path.stat().st_mtime_ns == before


def test_a_real_a3c_run_writes_outcomes_that_agree_with_the_returns(pommerman_study):
    run, study_dir = pommerman_study
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    (trial_dir,) = trial_dirs(study_dir)
    assert json.loads((trial_dir / "params.json").read_text())["network"] == "paper_pommerman"
    episodes = read_csv(trial_dir / "episodes.csv")
    assert len(episodes) >= 20 and list(episodes[0]) == list(EPISODE_COLUMNS)
    for row in episodes:
        assert row["outcome"] in OUTCOMES and float(row["episode_return"]) in RETURNS[row["outcome"]], row
    assert "loss" in {row["outcome"] for row in episodes}  # a barely trained learner mostly blows itself up


def test_a_real_a3c_run_is_reported_by_win_rate(pommerman_study, tmp_path):
    _, study_dir = pommerman_study
    summary = read_csv(study_dir / "analysis" / "summary.csv")  # written by the runner when the study ended
    assert 0.0 <= float(summary[0]["final_win_rate_mean"]) <= 1.0 and int(summary[0]["games"]) >= 20
    report = write_report(
        load_results(study_dir), tmp_path / "analysis", window=10, calibration_episodes=0, resamples=200
    )
    assert (report.out / WIN_RATE_PNG).exists() and "## Win rate" in (report.out / "summary.md").read_text()
