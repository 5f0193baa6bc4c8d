"""`EpisodesCsvCallback` on a real Tune `Trial`: rows appended per result, replayed iterations not kept twice."""

import csv

import pytest
from ray.train._internal.storage import StorageContext
from ray.tune.experiment import Trial

from rl_tp.experiment.episodes import EPISODES_KEY, EpisodesCsvCallback


@pytest.fixture
def trial(ray_session, tmp_path):
    storage = StorageContext(storage_path=str(tmp_path), experiment_dir_name="study", trial_dir_name="PPO_trial")
    return Trial("PPO", config={}, stub=True, storage=storage, trial_id="abc_00000")


def report(callback, trial, iteration, episodes):
    result = {
        "training_iteration": iteration,
        "time_total_s": 1.5 * iteration,
        "env_runners": {"num_env_steps_sampled_lifetime": 100 * iteration},
        EPISODES_KEY: episodes,
    }
    callback.on_trial_result(iteration=iteration, trials=[trial], trial=trial, result=result)
    return result


def rows(trial):
    with open(f"{trial.local_path}/episodes.csv", newline="") as handle:
        return [
            (int(r["training_iteration"]), float(r["episode_return"]), int(r["episode_length"]), float(r["env_steps"]))
            for r in csv.DictReader(handle)
        ]


def test_rows_are_appended_and_the_key_leaves_the_result(trial):
    callback = EpisodesCsvCallback()
    result = report(callback, trial, 1, [(10.0, 10), (12.0, 12)])
    assert EPISODES_KEY not in result, "Tune's loggers must not see the episode list"
    report(callback, trial, 2, [])
    report(callback, trial, 3, [(30.0, 30)])
    assert rows(trial) == [(1, 10.0, 10, 100.0), (1, 12.0, 12, 100.0), (3, 30.0, 30, 300.0)]


def test_a_replayed_iteration_replaces_the_rows_it_wrote_before(trial):
    callback = EpisodesCsvCallback()
    report(callback, trial, 1, [(1.0, 1)])
    report(callback, trial, 2, [(2.0, 2)])
    report(callback, trial, 3, [(3.0, 3)])
    report(callback, trial, 2, [(20.0, 20)])  # restored from the checkpoint of iteration 1
    assert rows(trial) == [(1, 1.0, 1, 100.0), (2, 20.0, 20, 200.0)]


def test_a_new_callback_instance_reads_what_the_file_already_holds(trial):
    report(EpisodesCsvCallback(), trial, 1, [(1.0, 1)])
    report(EpisodesCsvCallback(), trial, 2, [(2.0, 2)])  # e.g. a restored driver
    report(EpisodesCsvCallback(), trial, 2, [(5.0, 5)])
    assert rows(trial) == [(1, 1.0, 1, 100.0), (2, 5.0, 5, 200.0)]
