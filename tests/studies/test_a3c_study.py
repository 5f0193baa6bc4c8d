"""The quickstart study (A3C vs A3C-TP on CartPole), shrunk to a few thousand env steps per trial,
through the real CLI."""

import pytest

from tests.conftest import QUICKSTART_ENV_STEPS
from tests.study_files import read_csv, trial_dirs


@pytest.fixture(scope="module")
def quickstart(quickstart_study):
    return quickstart_study


def test_quickstart_runs_every_a3c_trial(quickstart):
    run, study_dir = quickstart
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    trials = trial_dirs(study_dir)
    assert [d.name.split("_")[0] for d in trials] == ["A3C"] * 4
    for trial_dir in trials:
        progress = read_csv(trial_dir / "progress.csv")
        assert float(progress[-1]["env_runners/num_env_steps_sampled_lifetime"]) >= QUICKSTART_ENV_STEPS
        assert progress[-1]["done"] == "True"
        episodes = read_csv(trial_dir / "episodes.csv")
        assert episodes, trial_dir
        assert all(float(e["episode_return"]) == float(e["episode_length"]) for e in episodes)
        steps = [float(e["env_steps"]) for e in episodes]
        assert steps == sorted(steps) and steps[-1] <= float(progress[-1]["env_runners/num_env_steps_sampled_lifetime"])


def test_quickstart_logs_tp_metrics_only_with_tp(quickstart):
    _, study_dir = quickstart
    for trial_dir in trial_dirs(study_dir):
        header = read_csv(trial_dir / "progress.csv")[-1]
        has_tp = "learners/default_policy/tp_loss" in header
        assert has_tp == ("coeff=0.5" in trial_dir.name), trial_dir.name
        if has_tp:
            assert 0.0 <= float(header["learners/default_policy/tp_target_mean"]) <= 1.0


def test_quickstart_summary_has_both_arms(quickstart):
    # The runner writes the analysis' summary (one definition of the final return) into STUDY/analysis/.
    run, study_dir = quickstart
    rows = read_csv(study_dir / "analysis" / "summary.csv")
    assert [(float(r["tp_coeff"]), int(r["seeds"])) for r in rows] == [(0.0, 2), (0.5, 2)]
    assert float(rows[1]["final_return_diff"]) == pytest.approx(
        float(rows[1]["final_return_mean"]) - float(rows[0]["final_return_mean"])
    )
    assert rows[1]["verdict"].startswith("too few seeds to conclude anything")


def test_a_run_without_the_dashboard_says_so(quickstart):
    # The suite's quickstart study runs with --no-dashboard (tests/conftest.py); test_study_run.py's has it on.
    run, _ = quickstart
    dashboard_lines = [line for line in run.stdout.splitlines() if line.startswith("Ray dashboard:")]
    assert dashboard_lines == ["Ray dashboard: off (--no-dashboard)"], run.stdout[-3000:]
