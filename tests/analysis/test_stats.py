"""The statistics on synthetic data whose answer is known."""

import numpy as np
import pytest
from scipy import stats as scipy_stats

from rl_tp.analysis import stats


def test_moving_average_is_trailing_and_starts_as_a_running_mean():
    np.testing.assert_allclose(stats.moving_average([1, 2, 3, 4, 5, 6], 3), [1, 1.5, 2, 3, 4, 5])
    np.testing.assert_allclose(stats.moving_average([4, 8], 1), [4, 8])
    with pytest.raises(ValueError):
        stats.moving_average([1, 2], 0)


def test_final_performance_is_the_mean_of_the_last_tenth():
    returns = np.arange(100.0)  # last 10 episodes: 90..99
    assert stats.final_performance(returns) == pytest.approx(94.5)
    assert stats.final_performance([3.0, 7.0]) == pytest.approx(7.0)  # at least one episode
    assert np.isnan(stats.final_performance([]))


def test_area_under_curve_is_the_mean_height():
    x = np.linspace(0, 10, 101)
    assert stats.area_under_curve(x, np.full_like(x, 3.0)) == pytest.approx(3.0)
    assert stats.area_under_curve(x, x) == pytest.approx(5.0)  # integral x dx over [0, 10] / 10
    assert stats.area_under_curve(x + 100, 2 * x) == pytest.approx(10.0)
    assert np.isnan(stats.area_under_curve([1.0], [1.0]))


def test_steps_to_threshold_is_the_first_crossing():
    steps = [100, 200, 300, 400, 500]
    curve = [0.0, 4.0, 9.0, 8.0, 12.0]
    assert stats.steps_to_threshold(steps, curve, 9.0) == 300
    assert stats.steps_to_threshold(steps, curve, 0.0) == 100
    assert np.isnan(stats.steps_to_threshold(steps, curve, 20.0))


def test_bootstrap_interval_covers_the_true_mean_about_95_percent_of_the_time():
    rng = np.random.default_rng(1)
    trials = 300
    hits = 0
    for _ in range(trials):
        sample = rng.normal(loc=2.0, scale=1.0, size=25)
        low, high = stats.bootstrap_interval(sample, resamples=999, rng=rng)
        assert low < sample.mean() < high
        hits += low <= 2.0 <= high
    assert 0.89 <= hits / trials <= 0.99  # percentile bootstrap slightly under-covers at n = 25


def test_difference_interval_covers_the_true_difference():
    rng = np.random.default_rng(2)
    trials, hits = 200, 0
    for _ in range(trials):
        a, b = rng.normal(5.0, 1.0, 20), rng.normal(3.0, 2.0, 15)
        low, high = stats.two_sample_interval(stats.mean_difference, a, b, resamples=999, rng=rng)
        hits += low <= 2.0 <= high
    assert 0.88 <= hits / trials <= 0.99


def test_intervals_are_nan_without_two_seeds_and_a_point_without_spread():
    assert all(np.isnan(stats.bootstrap_interval([1.0])))
    assert stats.bootstrap_interval([2.0, 2.0, 2.0]) == (2.0, 2.0)
    assert all(np.isnan(stats.two_sample_interval(stats.mean_difference, [1.0, 2.0], [3.0])))


def test_welch_p_value_matches_the_textbook_formula_and_scipy():
    a = np.array([27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1, 21.9, 22.6, 23.1, 19.6, 19.0, 21.7, 21.4])
    b = np.array([27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0, 24.8, 20.2, 21.9, 22.1, 22.9, 20.5, 24.4])
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    t = (a.mean() - b.mean()) / np.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    expected = 2 * scipy_stats.t.sf(abs(t), df)
    assert stats.welch_p_value(a, b) == pytest.approx(expected, rel=1e-10)
    assert stats.welch_p_value(a, b) == pytest.approx(scipy_stats.ttest_ind(a, b, equal_var=False).pvalue)
    assert stats.welch_p_value(a, b) == pytest.approx(
        0.021, abs=1e-3
    )  # Wikipedia's Welch example 1: t = -2.46, p = 0.021
    assert np.isnan(stats.welch_p_value([1.0], [2.0, 3.0]))


def test_std_ratio_is_the_ratio_of_sample_standard_deviations_and_its_interval_brackets_a_known_ratio():
    a, b = [1.0, 2.0, 3.0, 4.0], [0.0, 4.0, 8.0, 12.0]  # std (ddof 1): 1.291 and 5.164
    assert stats.std_ratio(a, b) == pytest.approx(0.25)
    assert stats.std_ratio(b, a) == pytest.approx(4.0)
    assert np.isinf(stats.std_ratio(a, [7.0, 7.0, 7.0]))  # a control that does not vary
    assert np.isnan(stats.std_ratio(a, [7.0])) and all(np.isnan(stats.std_ratio_interval(a, [7.0])))
    rng = np.random.default_rng(4)
    trials, hits, below_one = 200, 0, 0
    for _ in range(trials):
        low, high = stats.std_ratio_interval(rng.normal(0.0, 1.0, 30), rng.normal(0.0, 3.0, 30), 999, rng=rng)
        hits += low <= 1 / 3 <= high
        below_one += high < 1.0
    assert 0.85 <= hits / trials <= 0.99
    assert below_one / trials > 0.95  # a three-fold spread is found at 30 seeds an arm


def test_the_std_ratio_interval_is_finite_and_ordered_at_five_seeds_where_resamples_repeat_one_value():
    # At 5 seeds an arm, about 1 resample in 600 repeats one seed (std 0): the interval stays defined.
    rng = np.random.default_rng(5)
    for _ in range(50):
        tp, baseline = rng.normal(0.0, 1.0, 5), rng.normal(0.0, 2.0, 5)
        low, high = stats.std_ratio_interval(tp, baseline, 2000, rng=rng)
        assert 0 <= low <= stats.std_ratio(tp, baseline) <= high < np.inf
    assert all(np.isnan(stats.std_ratio_interval([1.0, 1.0], [2.0, 2.0])))  # neither arm varies: no ratio
