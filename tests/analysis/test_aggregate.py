"""The aggregate's bootstraps are reproducible (the same seed gives the same interval and profile bands, run after
run) and leave NumPy's global generator as they found it."""

import numpy as np
import pandas as pd

from rl_tp.analysis.aggregate import aggregate_figure, iqm_estimates, probability_of_improvement_estimate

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


def figure_numbers(figure) -> list:
    """What the aggregate figure draws: the IQM bars (left), the profiles and their bootstrap bands (right)."""
    left, right = figure.axes[:2]
    bars = [(patch.get_x(), patch.get_width()) for patch in left.patches]
    profiles = [line.get_ydata().tolist() for line in right.get_lines()]
    bands = [path.vertices.tolist() for collection in right.collections for path in collection.get_paths()]
    return [bars, profiles, bands]


def test_aggregate_figure_is_reproducible_and_leaves_the_global_generator_as_it_was():
    """Both rliable calls (the IQM intervals and the performance profiles) are seeded, then the state restored."""
    rng = np.random.default_rng(3)
    scores = pd.DataFrame(
        [
            {"algorithm": "A3C", "tp_coeff": coeff, "environment": f"env{env}", "final_return": rng.normal(coeff + env)}
            for env in range(5)
            for coeff in (0.0, 0.5)
            for _ in range(4)
        ]
    )
    np.random.seed(123)
    expected = np.random.random(3)
    np.random.seed(123)
    first = figure_numbers(aggregate_figure(scores, resamples=100, seed=0))
    assert np.array_equal(np.random.random(3), expected)
    assert first[2], "the profiles' bootstrap bands are missing"
    assert figure_numbers(aggregate_figure(scores, resamples=100, seed=0)) == first
    assert figure_numbers(aggregate_figure(scores, resamples=100, seed=1))[2] != first[2]
