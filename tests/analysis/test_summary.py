"""The summary table on synthetic studies whose scores are known."""

import numpy as np
import pytest

from rl_tp.analysis import load_results, stats
from rl_tp.analysis.summary import METRICS, summarize, summary_markdown, trial_scores


def flat(value, episodes=20):
    return [float(value)] * episodes


def test_scores_per_trial_are_exact(make_study):
    # 20 episodes, 5 per iteration, 100 steps per iteration: episodes 1..20 with returns 0..19.
    study = load_results(make_study({(0.0, 0): range(20)}))
    score = trial_scores(study, window=1).iloc[0]
    assert score["final_return"] == pytest.approx(18.5)  # last 10% = episodes 19, 20 (returns 18, 19)
    assert score["threshold"] == pytest.approx(18.5)  # default: the baseline's mean final return
    assert score["steps_to_threshold"] == 400  # return 19 first reached in iteration 4
    # Window 1, last episode of each iteration: (100, 4), (200, 9), (300, 14), (400, 19): mean height 11.5.
    assert score["auc"] == pytest.approx(11.5)


def test_a_study_with_no_episode_to_score_is_an_empty_table_and_one_line_not_a_key_error(make_study):
    study_dir = make_study({(0.0, 0): [1.0], (0.5, 0): [2.0]})
    for episodes in study_dir.glob("*/episodes.csv"):
        episodes.write_text(episodes.read_text().splitlines()[0] + "\n")  # Trials that ended before an episode.
    scores = trial_scores(load_results(study_dir), window=1)
    assert scores.empty and {"setting", "tp_coeff", "final_return", "steps_to_threshold"} <= set(scores.columns)
    with pytest.raises(ValueError, match="^no trial has reported an episode yet: nothing to summarise$"):
        summarize(scores)


def test_tp_better_with_enough_seeds(make_study):
    rng = np.random.default_rng(0)
    trials = {(0.0, s): flat(10 + rng.normal()) for s in range(4)}
    trials |= {(0.5, s): flat(20 + rng.normal()) for s in range(4)}
    table = summarize(trial_scores(load_results(make_study(trials)), window=5), resamples=2000)
    tp = table[table["tp_coeff"] == 0.5].iloc[0]
    assert tp["seeds"] == 4
    assert tp["final_return_diff"] == pytest.approx(10, abs=2)
    assert tp["final_return_diff_ci_low"] > 5 and tp["final_return_p_value"] < 0.001
    assert tp["verdict"].startswith("TP better")
    assert table[table["tp_coeff"] == 0.0].iloc[0]["verdict"] == "baseline"


def test_no_difference_is_not_called_a_win(make_study):
    rng = np.random.default_rng(3)
    trials = {(c, s): flat(10 + rng.normal()) for c in (0.0, 0.5) for s in range(5)}
    tp = summarize(trial_scores(load_results(make_study(trials)), window=5), resamples=2000).iloc[1]
    assert tp["final_return_diff_ci_low"] < 0 < tp["final_return_diff_ci_high"]
    assert tp["verdict"].startswith("no detectable difference")


def test_two_seeds_are_said_to_be_too_few_however_large_the_gap(make_study):
    trials = {(0.0, 0): flat(10), (0.0, 1): flat(11), (0.5, 0): flat(100), (0.5, 1): flat(101)}
    study = load_results(make_study(trials))
    table = summarize(trial_scores(study, window=5), resamples=500)
    assert table.iloc[1]["verdict"].startswith("too few seeds to conclude anything")
    text = summary_markdown(table, 5, 500, study.problems)
    assert "**Too few seeds to conclude anything**" in text
    assert text.count("\n| A3C CartPole-v1 |") == 2


def test_a_trial_that_never_reaches_the_threshold_is_counted_not_averaged(make_study):
    trials = {(0.0, 0): flat(10), (0.5, 0): flat(5), (0.5, 1): flat(20)}
    table = summarize(trial_scores(load_results(make_study(trials)), window=1), resamples=500)
    tp = table[table["tp_coeff"] == 0.5].iloc[0]
    assert tp["reached_threshold"] == "1/2" and tp["steps_to_threshold_mean"] == 100


def test_the_spread_ratio_compares_the_arms_final_returns_over_seeds_and_moves_no_other_interval(make_study):
    baseline, tp = [0.0, 4.0, 8.0, 12.0], [5.0, 6.0, 7.0, 8.0]  # std 5.164 and 1.291: ratio 0.25
    trials = {(0.0, s): flat(v) for s, v in enumerate(baseline)} | {(0.5, s): flat(v) for s, v in enumerate(tp)}
    study = load_results(make_study(trials))
    table = summarize(trial_scores(study, window=5), resamples=2000)
    base_row, tp_row = table.iloc[0], table.iloc[1]
    assert tp_row["final_return_std_ratio"] == pytest.approx(0.25)
    assert tp_row["final_return_std_ratio_ci_low"] < 0.25 < tp_row["final_return_std_ratio_ci_high"]
    assert np.isnan(base_row["final_return_std_ratio"]) and np.isnan(base_row["final_return_std_ratio_ci_low"])
    # The spread draws from a stream of its own: every other interval is the one the main stream
    # (`default_rng(seed)`, drawn group by group and metric by metric) gives without it.
    scores, rng = trial_scores(study, window=5), np.random.default_rng(0)
    for (_, row), coeff in zip(table.iterrows(), (0.0, 0.5), strict=True):
        group, control = scores[scores["tp_coeff"] == coeff], scores[scores["tp_coeff"] == 0.0]
        for metric in METRICS:
            alone = stats.estimates(
                group[metric].to_numpy(dtype=float),
                control[metric].to_numpy(dtype=float) if coeff else None,
                2000,
                rng,
            )
            np.testing.assert_equal({k: row[f"{metric}_{k}"] for k in alone}, alone)
    text = summary_markdown(table, 5, 2000, study.problems)
    assert "| 0.25 [" in text and "std of final return, TP / baseline" in text
