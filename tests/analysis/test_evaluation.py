"""What `rl_tp.evaluate` prints, from synthetic roll-outs (Pommerman outcomes included)."""

import numpy as np

from rl_tp.analysis.evaluation import evaluation_lines, pommerman_outcome
from rl_tp.analysis.rollout import EpisodeRollout


def rollout(episode_return, length, info=None):
    return EpisodeRollout(episode_return, length, np.zeros(length), info or {})


def test_return_and_length_statistics():
    lines = evaluation_lines([rollout(10.0, 10), rollout(30.0, 20)])
    assert lines == [
        "episodes: 2",
        "return: 20.000 ± 10.000 (min 10.000, max 30.000)",
        "episode length: 15.0 ± 5.0 (min 10, max 20)",
    ]


def test_pommerman_outcomes_are_from_the_learners_side():
    assert pommerman_outcome({"learner_id": 1, "winners": [1]}) == "win"
    assert pommerman_outcome({"learner_id": 0, "winners": [1]}) == "loss"
    assert pommerman_outcome({"learner_id": 0}) == "tie"  # double death or the step limit
    games = [
        rollout(1.0, 50, {"learner_id": 0, "winners": [0]}),
        rollout(-1.0, 60, {"learner_id": 1, "winners": [0]}),
        rollout(1.0, 70, {"learner_id": 1, "winners": [1]}),
        rollout(-1.0, 800, {"learner_id": 0}),
    ]
    assert evaluation_lines(games)[-1] == "win rate: 0.50, loss rate: 0.25, tie rate: 0.25"
