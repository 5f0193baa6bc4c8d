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


def test_a_stored_figure_is_read_in_place_of_the_checkpoint_and_none_without_either(tmp_path):
    """`stored_or_played`'s order: the trial folder's stored file, else the play on its checkpoint, else None."""
    import pandas as pd

    from rl_tp.analysis.study import Study

    checkpoint = tmp_path / "played" / "checkpoint_000003"
    trials = pd.DataFrame(
        {"trial": ["stored", "played", "untrained"], "checkpoint": [str(checkpoint), str(checkpoint), None]}
    )
    study = Study(path=tmp_path, trials=trials, episodes=pd.DataFrame(), iterations=pd.DataFrame())
    (tmp_path / "stored").mkdir()
    (tmp_path / "stored" / "figure.json").write_text('{"return_mean": 12.5}')
    played = []

    def play(path: Path) -> dict:
        played.append(path)
        return {"checkpoint": path.name}

    assert learning_frozen.stored_or_played(study, "stored", "figure.json", play) == {"return_mean": 12.5}
    assert played == []  # A stored figure is never played again.
    assert learning_frozen.stored_or_played(study, "played", "figure.json", play) == {"checkpoint": "checkpoint_000003"}
    assert played == [checkpoint]
    assert learning_frozen.stored_or_played(study, "played", "figure.json", None) is None  # Not asked for.
    assert learning_frozen.stored_or_played(study, "untrained", "figure.json", play) is None  # No checkpoint.
    assert played == [checkpoint]
