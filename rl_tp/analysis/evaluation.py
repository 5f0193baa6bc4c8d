"""What `python -m rl_tp.evaluate` prints about a set of roll-outs.

Mean +- std of the return and of the episode length, and for Pommerman
(whose infos carry `learner_id`) the learner's win / loss / tie rates: a win
when it is among the `winners`, a loss when the opponent is, a tie otherwise
(double death or the step limit): the rule of `episodes.csv`'s `outcome`
column (`rl_tp.experiment.outcomes`), so evaluation and training agree.
"""

from __future__ import annotations

from typing import List, Sequence

import numpy as np

from rl_tp.analysis.rollout import EpisodeRollout
from rl_tp.experiment.outcomes import OUTCOMES, pommerman_outcome


def evaluation_lines(rollouts: Sequence[EpisodeRollout]) -> List[str]:
    """Human-readable lines: return and length statistics, plus outcome rates for Pommerman."""
    returns = np.array([r.episode_return for r in rollouts], dtype=float)
    lengths = np.array([r.length for r in rollouts], dtype=float)
    lines = [
        f"episodes: {len(rollouts)}",
        f"return: {returns.mean():.3f} ± {returns.std():.3f} (min {returns.min():.3f}, max {returns.max():.3f})",
        f"episode length: {lengths.mean():.1f} ± {lengths.std():.1f} (min {lengths.min():.0f}, max {lengths.max():.0f})",
    ]
    if all("learner_id" in r.final_info for r in rollouts):
        outcomes = [pommerman_outcome(r.final_info) for r in rollouts]
        lines.append(", ".join(f"{name} rate: {outcomes.count(name) / len(outcomes):.2f}" for name in OUTCOMES))
    return lines
