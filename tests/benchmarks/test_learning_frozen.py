"""`benchmarks/learning_frozen.py`'s per-arm figures of the final checkpoints' frozen play, on numbers known by hand.

Its play itself (and the report that carries it) is tested on real checkpoints in test_study_archive.py.
"""

import importlib
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
learning_frozen = importlib.import_module("learning_frozen")


def seed(greedy: float, sampled: float) -> dict:
    """A seed's record as the report holds it, with only what the figures read."""
    modes = {"greedy": {"return_mean": greedy}, "sampled": {"return_mean": sampled}}
    return {"frozen_play": {"modes": modes}}


def test_an_arm_is_the_mean_of_its_seeds_and_tp_is_compared_with_the_baseline():
    baseline = [seed(100.0, 10.0), seed(200.0, 30.0), seed(150.0, 20.0)]
    tp = [seed(250.0, 40.0), seed(300.0, 20.0), seed(260.0, 60.0)]
    own = learning_frozen.frozen_figures(baseline, [], np.random.default_rng(0))  # The baseline's own row.
    assert own["frozen_greedy_seeds"] == 3 and own["frozen_greedy_return"] == pytest.approx(150.0)
    assert own["frozen_greedy_return_ci_low"] <= 150.0 <= own["frozen_greedy_return_ci_high"]
    assert not any("difference" in key or "improvement" in key for key in own)  # The baseline is not compared.
    figures = learning_frozen.frozen_figures(tp, baseline, np.random.default_rng(0))
    assert figures["frozen_greedy_difference"] == pytest.approx(270.0 - 150.0)
    assert figures["frozen_greedy_p_improvement"] == 1.0  # Every TP seed above every baseline seed.
    assert figures["frozen_sampled_difference"] == pytest.approx(40.0 - 20.0)
    # Sampled: 40 beats 3, 20 beats 10 and ties 20 (a half), 60 beats 3: (3 + 1.5 + 3) / 9.
    assert figures["frozen_sampled_p_improvement"] == pytest.approx(7.5 / 9)
    low, high = figures["frozen_sampled_difference_ci_low"], figures["frozen_sampled_difference_ci_high"]
    assert low < 20.0 < high and low >= 10.0 - 30.0 and high <= 60.0 - 10.0


def test_seeds_without_frozen_play_are_left_out_and_one_seed_has_no_interval():
    baseline = [seed(100.0, 10.0), {"final_return": 1.0}]  # The second seed's trial was packed without it.
    figures = learning_frozen.frozen_figures(baseline, [], np.random.default_rng(0))
    assert figures["frozen_greedy_seeds"] == 1 and figures["frozen_greedy_return"] == 100.0
    assert math.isnan(figures["frozen_greedy_return_ci_low"]) and math.isnan(figures["frozen_greedy_return_ci_high"])
    assert learning_frozen.frozen_figures([{}], [{}], np.random.default_rng(0)) == {}
    assert learning_frozen.frozen_text(seed(1.5, -2.25)) == "1.50 / -2.25" and learning_frozen.frozen_text({}) == ""
