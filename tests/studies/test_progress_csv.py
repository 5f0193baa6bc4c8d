"""`progress.csv` keeps the columns a trial's later results bring (Tune fixes them at the first row)."""

import csv

from ray import tune

from rl_tp.recording.progress_csv import ResumableCSVLoggerCallback


def _late_columns_trainable(config):
    """Iteration 1 reports before any EnvRunner did, as a trial on a busy machine can; 2 and 3 bring more keys."""
    tune.report({"steps": 0})
    tune.report({"steps": 100, "env_runners": {"episode_return_mean": 21.5}})
    tune.report(
        {"steps": 200, "env_runners": {"episode_return_mean": 30.0}, "learners": {"default_policy": {"tp_loss": 0.25}}}
    )


def test_columns_that_appear_after_the_first_row_are_kept(ray_session, tmp_path):
    tuner = tune.Tuner(
        _late_columns_trainable,
        run_config=tune.RunConfig(
            name="late", storage_path=str(tmp_path), callbacks=[ResumableCSVLoggerCallback()], verbose=0
        ),
    )
    assert not tuner.fit().errors
    (progress,) = tmp_path.glob("late/*/progress.csv")
    with progress.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [int(row["training_iteration"]) for row in rows] == [1, 2, 3]
    assert [row["steps"] for row in rows] == ["0", "100", "200"]
    assert [row["env_runners/episode_return_mean"] for row in rows] == ["", "21.5", "30.0"]
    assert [row["learners/default_policy/tp_loss"] for row in rows] == ["", "", "0.25"]
    assert all(None not in row for row in rows)  # No row is longer than the header.
