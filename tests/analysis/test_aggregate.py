"""The aggregate's bootstrap intervals are reproducible: the same seed gives the same interval, run after run."""

import numpy as np

from rl_tp.analysis.aggregate import iqm_estimates, probability_of_improvement_estimate

SCORES_X = np.random.default_rng(1).normal(1.0, 0.3, size=(5, 3))
SCORES_Y = np.random.default_rng(2).normal(0.9, 0.3, size=(5, 3))


def test_iqm_interval_is_the_same_for_the_same_seed_and_moves_with_it():
    first = iqm_estimates({"tp": SCORES_X}, resamples=500, seed=0)
    np.random.random(7)  # whatever else drew from NumPy's global generator in between
    assert iqm_estimates({"tp": SCORES_X}, resamples=500, seed=0) == first
    point, low, high = first["tp"]
    assert low < point < high
    assert iqm_estimates({"tp": SCORES_X}, resamples=500, seed=1)["tp"][1:] != (low, high)


def test_probability_of_improvement_interval_is_the_same_for_the_same_seed():
    first = probability_of_improvement_estimate(SCORES_X, SCORES_Y, resamples=500, seed=0)
    np.random.random(7)
    assert probability_of_improvement_estimate(SCORES_X, SCORES_Y, resamples=500, seed=0) == first
    assert 0.0 <= first[1] <= first[0] <= first[2] <= 1.0


def test_the_global_generator_is_left_as_it_was():
    np.random.seed(123)
    expected = np.random.random(3)
    np.random.seed(123)
    iqm_estimates({"tp": SCORES_X}, resamples=100, seed=0)
    assert np.array_equal(np.random.random(3), expected)
