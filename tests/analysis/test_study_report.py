"""The study file's `report:` keys: checked like every key, recorded in each trial's params.json, read by the analysis.

Both `rl-tp analyze` and `benchmarks/learning.py` (tests/benchmarks/test_learning_study.py) take the window,
the return threshold and the win-rate target from there unless a flag says otherwise.
"""

import csv
import json
from dataclasses import fields
from pathlib import Path

import pytest

from rl_tp.analysis import load_results
from rl_tp.analysis.study import Reporting
from rl_tp.cli import main
from rl_tp.recording.tables import EPISODE_COLUMNS, EPISODES_FILE, append_rows
from rl_tp.study.errors import StudyError
from rl_tp.study.load import load_study_file
from rl_tp.study.schema import ReportOptions
from rl_tp.study.trials import expand_trials
from rl_tp.validation import option_names
from tests.study_files import tiny_study, write_study

REPORT_LINE = 13
"""`tiny_study` writes its fixed keys on lines 1-12, then `extra`: the `report:` section starts on line 13."""
RETURNS = {  # (tp_coeff, seed) -> the trial's episode returns in order, one episode per 100 env steps.
    (0.0, 0): [0, 0, 1, 1, 2, 2, 3, 3, 4, 4],
    (0.0, 1): [0, 0, 0, 0, 1, 1, 1, 1, 2, 2],
    (0.5, 0): [1, 1, 2, 2, 3, 3, 4, 4, 5, 5],
    (0.5, 1): [0, 1, 1, 2, 2, 3, 3, 4, 4, 5],
}
STEPS_PER_EPISODE = 100


def study_text(report: str) -> str:
    return tiny_study("reported", extra=f"report:\n{report}")


def test_the_analysis_reads_exactly_the_keys_the_schema_checks():
    assert tuple(f.name for f in fields(Reporting)) == option_names(ReportOptions)


def test_report_keys_are_parsed_and_recorded_in_every_trials_settings(tmp_path):
    path = write_study(tmp_path, study_text("  threshold: 2\n  win_rate_target: 0.75\n  window: 4\n"))
    study = load_study_file(str(path), [])
    assert study.report == ReportOptions(threshold=2.0, win_rate_target=0.75, window=4)
    trials = expand_trials(study)
    assert len(trials) == 4
    assert [settings["report"] for _, settings in trials] == [
        {"threshold": 2.0, "win_rate_target": 0.75, "window": 4}
    ] * 4
    assert all("report" not in ".".join(path) for swept, _ in trials for path in swept)  # Never a swept key.


def test_a_study_without_report_keys_records_them_unset(tmp_path):
    study = load_study_file(str(write_study(tmp_path, tiny_study("plain"))), [])
    assert study.report == ReportOptions()
    assert study.settings_space()["report"] == {"threshold": None, "win_rate_target": None, "window": None}


@pytest.mark.parametrize(
    "report, key, line, message, allowed",
    [
        ("  win_rate_target: 1.5\n", "win_rate_target", 1, "must be in (0, 1] (a share of games won), got 1.5",
         "a number in (0, 1]"),
        ("  win_rate_target: 0\n", "win_rate_target", 1, "must be in (0, 1] (a share of games won), got 0",
         "a number in (0, 1]"),
        ("  window: 0\n", "window", 1, "must be >= 1, got 0", "an integer >= 1"),
        ("  window: 2.5\n", "window", 1, "must be an integer, got float 2.5", "an integer >= 1"),
        ("  threshold: high\n", "threshold", 1, "must be a number, got the string 'high'", "a number"),
        ("  window: {grid_search: [4, 8]}\n", "window", 1, "cannot be swept: it applies to the whole study",
         "a single value"),
        ("  window: 4\n  treshold: 1\n", "treshold", 2, "unknown key 'treshold' (did you mean 'threshold'?)",
         "threshold, win_rate_target, window"),
    ],
)  # fmt: skip
def test_a_bad_report_key_is_one_line_naming_key_and_line(tmp_path, report, key, line, message, allowed):
    path = write_study(tmp_path, study_text(report))
    with pytest.raises(StudyError) as error:
        load_study_file(str(path), [])
    assert error.value.one_line() == (
        f"error: {path}: report.{key} (line {REPORT_LINE + line}): {message}; allowed: {allowed}"
    )


def test_a_bad_report_key_from_set_says_so(tmp_path):
    path = write_study(tmp_path, tiny_study("plain"))
    with pytest.raises(StudyError) as error:
        load_study_file(str(path), ["report.window=-3"])
    assert error.value.one_line() == (
        f"error: {path}: report.window (from --set): must be >= 1, got -3; allowed: an integer >= 1"
    )


def write_run(tmp_path: Path, report: str) -> Path:
    """A finished study folder as the runner leaves it: per trial the settings Tune resolves (params.json, which
    Tune writes from them) and the episodes of `RETURNS` in episodes.csv, written by the project's writer."""
    study = load_study_file(str(write_study(tmp_path, study_text(report))), [])
    study_dir = tmp_path / "results" / study.name
    for index, (_, settings) in enumerate(expand_trials(study)):
        trial = study_dir / f"PPO_CartPole-v1_{index:05d}_{index}"
        trial.mkdir(parents=True)
        (trial / "params.json").write_text(json.dumps(settings))
        rows = [
            [trial.name, i, i * STEPS_PER_EPISODE, float(i), float(value), 10, ""]
            for i, value in enumerate(RETURNS[(settings["tp"]["coeff"], settings["seed"])], start=1)
        ]
        append_rows(trial / EPISODES_FILE, EPISODE_COLUMNS, rows)
    return study_dir


def summary_rows(study_dir: Path, *flags: str) -> dict[float, dict]:
    """`rl-tp analyze STUDY FLAGS...`'s summary.csv, by TP coefficient."""
    out = study_dir / "analysis"
    assert main(["analyze", str(study_dir), "--resamples", "50", "--calibration-episodes", "0", *flags]) == 0
    with (out / "summary.csv").open(newline="") as handle:
        return {float(row["tp_coeff"]): row for row in csv.DictReader(handle)}


def test_analyze_scores_a_study_by_its_own_window_and_threshold(tmp_path):
    study_dir = write_run(tmp_path, "  threshold: 2\n  window: 4\n")
    assert load_results(study_dir).reporting == Reporting(threshold=2.0, window=4)
    baseline, tp = summary_rows(study_dir).values()
    assert float(baseline["threshold"]) == float(tp["threshold"]) == 2.0
    # The 4-episode trailing mean first reaches 2 at episode 7 (baseline seed 0; seed 1 never does),
    # at episodes 5 and 6 (TP seeds 0 and 1).
    assert baseline["reached_threshold"] == "1/2" and float(baseline["steps_to_threshold_mean"]) == 700
    assert tp["reached_threshold"] == "2/2" and float(tp["steps_to_threshold_mean"]) == 550


def test_analyze_flags_override_the_study_files_report_keys(tmp_path):
    study_dir = write_run(tmp_path, "  threshold: 2\n  window: 4\n")
    baseline, tp = summary_rows(study_dir, "--threshold", "3", "--window", "2").values()
    assert float(baseline["threshold"]) == float(tp["threshold"]) == 3.0
    # The 2-episode trailing mean first reaches 3 at episode 8 (baseline seed 0), 6 and 7 (TP seeds 0 and 1).
    assert baseline["reached_threshold"] == "1/2" and float(baseline["steps_to_threshold_mean"]) == 800
    assert tp["reached_threshold"] == "2/2" and float(tp["steps_to_threshold_mean"]) == 650


def test_without_report_keys_the_threshold_is_the_baselines_mean_final_return(tmp_path):
    study_dir = write_run(tmp_path, "  threshold: null\n")
    assert load_results(study_dir).reporting == Reporting()
    baseline, tp = summary_rows(study_dir, "--window", "4").values()
    # Final return: the mean of each trial's last 10% of episodes, its last one here: (4 + 2) / 2.
    assert float(baseline["threshold"]) == float(tp["threshold"]) == 3.0


def test_trials_that_disagree_on_a_report_key_are_noted_and_the_key_not_used(tmp_path):
    study_dir = write_run(tmp_path, "  threshold: 2\n")
    first = next(study_dir.glob("*_00000_0/params.json"))
    params = json.loads(first.read_text())
    params["report"]["threshold"] = 5
    first.write_text(json.dumps(params))
    study = load_results(study_dir)
    assert study.reporting == Reporting()
    assert "the trials' params.json disagree on report.threshold (2.0, 5); not used" in study.problems
