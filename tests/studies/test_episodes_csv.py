"""`EpisodesCsvCallback` on a real Tune `Trial`: rows appended per result, replayed iterations not kept twice."""

import csv

import pytest

from rl_tp.recording.episodes import EPISODES_KEY, EpisodesCsvCallback
from tests.study_files import report_result, stub_trial


@pytest.fixture
def trial(ray_session, tmp_path):
    return stub_trial(tmp_path, "PPO")


def rows(trial):
    with open(f"{trial.local_path}/episodes.csv", newline="") as handle:
        return [
            (int(r["training_iteration"]), float(r["episode_return"]), int(r["episode_length"]), float(r["env_steps"]))
            for r in csv.DictReader(handle)
        ]


def test_rows_are_appended_and_the_key_leaves_the_result(trial):
    callback = EpisodesCsvCallback()
    result = report_result(callback, trial, 1, [(10.0, 10), (12.0, 12)])
    assert EPISODES_KEY not in result, "Tune's loggers must not see the episode list"
    report_result(callback, trial, 2, [])
    report_result(callback, trial, 3, [(30.0, 30)])
    assert rows(trial) == [(1, 10.0, 10, 100.0), (1, 12.0, 12, 100.0), (3, 30.0, 30, 300.0)]


def test_a_replayed_iteration_replaces_the_rows_it_wrote_before(trial):
    callback = EpisodesCsvCallback()
    report_result(callback, trial, 1, [(1.0, 1)])
    report_result(callback, trial, 2, [(2.0, 2)])
    report_result(callback, trial, 3, [(3.0, 3)])
    report_result(callback, trial, 2, [(20.0, 20)])  # restored from the checkpoint of iteration 1
    assert rows(trial) == [(1, 1.0, 1, 100.0), (2, 20.0, 20, 200.0)]


def test_a_new_callback_instance_reads_what_the_file_already_holds(trial):
    report_result(EpisodesCsvCallback(), trial, 1, [(1.0, 1)])
    report_result(EpisodesCsvCallback(), trial, 2, [(2.0, 2)])  # e.g. a restored driver
    report_result(EpisodesCsvCallback(), trial, 2, [(5.0, 5)])
    assert rows(trial) == [(1, 1.0, 1, 100.0), (2, 5.0, 5, 200.0)]
