"""Win rates on hand-made Mini Pommerman episode tables whose numbers are known, and old tables without outcomes."""

import csv
import json

import numpy as np
import pytest
from PIL import Image

from rl_tp.analysis import figures, load_results, outcomes, stats
from rl_tp.analysis.report import WIN_RATE_PNG, write_report
from rl_tp.recording.tables import EPISODE_COLUMNS

POMMERMAN = "rl_tp/MiniPommerman-v0"
RETURNS = {"W": 1.0, "L": -1.0, "T": 0.0}
NAMES = {"W": "win", "L": "loss", "T": "tie"}


@pytest.fixture
def outcome_study(make_study):
    """`outcome_study({(coeff, seed): "LLWT...", ...})`: a Pommerman study whose episodes.csv has the outcome column.

    Two games per iteration, 100 env steps per iteration (game i is stamped with ceil(i / 2) * 100 steps).
    """

    def make(trials, **kwargs):
        study_dir = make_study(
            {key: [RETURNS[c] for c in games] for key, games in trials.items()},
            env_id=POMMERMAN,
            episodes_per_iteration=2,
            **kwargs,
        )
        for trial_dir in (p.parent for p in study_dir.glob("*/params.json")):
            params = json.loads((trial_dir / "params.json").read_text())
            games = trials.get((params["tp"]["coeff"], params["seed"]))
            path = trial_dir / "episodes.csv"
            with path.open(newline="") as handle:
                rows = list(csv.reader(handle))[1:]
            if games is None or len(rows) != len(games) or len(rows[0]) != len(EPISODE_COLUMNS) - 1:
                continue  # Written by an earlier call: already has its outcomes.
            with path.open("w", newline="") as handle:
                writer = csv.writer(handle)
                writer.writerow(EPISODE_COLUMNS)
                writer.writerows(row + [NAMES[c]] for row, c in zip(rows, games, strict=True))
        return study_dir

    return make


def scores_of(study_dir, window):
    return outcomes.trial_outcome_scores(load_results(study_dir), window).set_index(["tp_coeff", "seed"])


def test_win_rate_scores_are_exact(outcome_study):
    # 10 losses, then 10 wins; window 4: the win rate is 0 up to game 10, then 0.25, 0.5, 0.75, 1.
    score = scores_of(outcome_study({(0.0, 0): "L" * 10 + "W" * 10}), window=4).loc[(0.0, 0)]
    assert score["games"] == 20
    assert score["steps_to_win_rate_50"] == 600  # game 12, iteration 6
    assert score["steps_to_win_rate_80"] == 700  # game 14 (1.0; game 13 is 0.75)
    assert (score["final_win_rate"], score["final_loss_rate"], score["final_tie_rate"]) == (1.0, 0.0, 0.0)
    # The curve against env steps, one point per iteration (games 2, 4, ..., 20): 0 x5, 0.5, 1 x4, over 900 steps.
    assert score["win_rate_auc"] == pytest.approx(400 / 900)


def test_the_win_rate_curve_is_the_moving_share_of_wins(outcome_study):
    study = load_results(outcome_study({(0.0, 0): "LWWTLLWW"}))
    curve = outcomes.trial_rate_curve(study.episodes, window=4, axis="episode")
    np.testing.assert_allclose(curve.y, [0, 1 / 2, 2 / 3, 2 / 4, 2 / 4, 1 / 4, 1 / 4, 2 / 4])
    ties = outcomes.trial_rate_curve(study.episodes, window=4, axis="env_steps", outcome="tie")
    np.testing.assert_allclose(ties.x, [100, 200, 300, 400])
    np.testing.assert_allclose(ties.y, [0, 1 / 4, 1 / 4, 0])


def test_the_final_split_counts_ties_apart_from_losses(outcome_study):
    # 40 games: the last 10% are W, L, T, T (returns +1, -1, 0, 0; a tie can also pay -1, at the step limit).
    score = scores_of(outcome_study({(0.0, 0): "L" * 36 + "WLTT"}), window=10).loc[(0.0, 0)]
    assert (score["final_win_rate"], score["final_loss_rate"], score["final_tie_rate"]) == (0.25, 0.25, 0.5)
    assert np.isnan(score["steps_to_win_rate_50"]) and np.isnan(score["steps_to_win_rate_80"])


def test_a_lucky_first_game_is_not_a_win_rate(outcome_study):
    # The running share after one won game is 1.0, but no full window of 4 games ever reaches 50%.
    study = load_results(outcome_study({(0.0, 0): "W" + "L" * 19}))
    played = outcomes.games(study.episodes)
    assert outcomes.steps_to_win_rate(played, 4, 0.5) is None
    assert outcomes.steps_to_win_rate(played, 1, 0.5) == 100


def test_probability_of_improvement_on_known_inputs():
    assert stats.probability_of_improvement([3, 4], [1, 2]) == 1.0
    assert stats.probability_of_improvement([1, 2], [3, 4]) == 0.0
    assert stats.probability_of_improvement([1, 2, 3], [2, 2, 2]) == 0.5  # 0 + 3/2 + 3 of 9 pairs
    assert stats.probability_of_improvement([0.5, 0.5], [0.5, 0.2]) == 0.75  # ties count half
    assert np.isnan(stats.probability_of_improvement([], [1.0]))
    no_spread = stats.two_sample_interval(stats.pairwise_improvement, [1.0, 1.0], [0.0, 0.0])
    assert no_spread == (1.0, 1.0)  # nothing to resample


def test_probability_of_improvement_agrees_with_rliable():
    from rliable import metrics

    rng = np.random.default_rng(0)
    x, y = rng.integers(0, 5, 7).astype(float), rng.integers(0, 5, 6).astype(float)  # many ties
    assert stats.probability_of_improvement(x, y) == pytest.approx(
        metrics.probability_of_improvement(x[:, None], y[:, None])
    )


def test_bootstrap_intervals_contain_their_estimates():
    rng = np.random.default_rng(1)
    treatment, control = rng.uniform(0.3, 0.9, 6), rng.uniform(0.1, 0.6, 5)
    low, high = stats.two_sample_interval(
        stats.pairwise_improvement, treatment, control, 2000, rng=np.random.default_rng(0)
    )
    assert 0 <= low <= stats.probability_of_improvement(treatment, control) <= high <= 1
    low, high = stats.two_sample_interval(stats.mean_difference, treatment, control, 2000, rng=np.random.default_rng(0))
    assert low <= treatment.mean() - control.mean() <= high


def test_tp_against_the_baseline(outcome_study):
    # Final win rates (last 2 of 20 games): baseline 0, 0.5, 0; TP 1, 0.5, 1.
    head = "L" * 18
    trials = {
        (0.0, 0): head + "LL",
        (0.0, 1): head + "WL",
        (0.0, 2): head + "LL",
        (0.5, 0): head + "WW",
        (0.5, 1): head + "WL",
        (0.5, 2): head + "WW",
    }
    table = outcomes.study_win_rates(load_results(outcome_study(trials)), window=4, resamples=2000)
    baseline, tp = table.iloc[0], table.iloc[1]
    assert (baseline["tp_coeff"], tp["tp_coeff"]) == (0.0, 0.5)
    assert (tp["win_rate_seeds"], tp["games"]) == (3, 60)
    assert tp["final_win_rate_mean"] == pytest.approx(2.5 / 3) and tp["final_win_rate_diff"] == pytest.approx(2 / 3)
    assert tp["final_win_rate_diff_ci_low"] <= tp["final_win_rate_diff"] <= tp["final_win_rate_diff_ci_high"]
    assert tp["final_win_rate_p_improvement"] == pytest.approx(8.5 / 9)  # only the 0.5-vs-0.5 pair is a tie
    assert (
        tp["final_win_rate_p_improvement_ci_low"]
        <= tp["final_win_rate_p_improvement"]
        <= tp["final_win_rate_p_improvement_ci_high"]
    )
    assert np.isnan(baseline["final_win_rate_p_improvement"]) and np.isnan(baseline["final_win_rate_diff"])
    # Only the TP seeds ending W, W reach 50% over a full window (games 17-20: L, L, W, W), at game 20.
    assert (baseline["reached_win_rate_50"], tp["reached_win_rate_50"], tp["reached_win_rate_80"]) == (
        "0/3",
        "2/3",
        "0/3",
    )
    assert tp["steps_to_win_rate_50_mean"] == 1000 and tp["steps_to_win_rate_50_std"] == 0


def test_a_study_with_outcomes_gets_the_figure_and_the_table(outcome_study, tmp_path):
    trials = {(c, s): ("LW" * 10 if c else "WWLL" * 5) for c in (0.0, 0.5) for s in range(3)}
    study = load_results(outcome_study(trials))
    report = write_report(study, tmp_path / "analysis", window=4, calibration_episodes=0, resamples=500)
    image = Image.open(report.out / WIN_RATE_PNG)
    assert image.size == (round(figures.PANEL_SIZE[0] * figures.DPI), round(figures.PANEL_SIZE[1] * 2 * figures.DPI))
    assert np.asarray(image.convert("RGB")).std() > 10
    with (report.out / "summary.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [float(r["final_win_rate_mean"]) for r in rows] == [0.0, 0.5]  # the last 2 of 20 games: L, L and L, W
    text = (report.out / "summary.md").read_text()
    assert (
        "## Win rate" in text and text.count("\n| A3C rl_tp/MiniPommerman-v0 |") == 4
    )  # 2 return rows, 2 win-rate rows


def test_old_episode_tables_without_outcomes_load_and_report_as_before(make_study, tmp_path):
    study = load_results(make_study({(c, s): list(range(20)) for c in (0.0, 0.5) for s in range(2)}))
    assert study.problems == [] and len(study.episodes) == 80
    assert study.episodes["outcome"].isna().all() and not outcomes.has_outcomes(study.episodes)
    assert outcomes.trial_outcome_scores(study, 5).empty and outcomes.study_win_rates(study, 5).empty
    report = write_report(study, tmp_path / "analysis", window=5, calibration_episodes=0, resamples=200)
    assert not (report.out / WIN_RATE_PNG).exists()
    with (report.out / "summary.csv").open(newline="") as handle:
        header = next(csv.reader(handle))
    assert not [c for c in header if "win" in c] and "## Win rate" not in (report.out / "summary.md").read_text()
