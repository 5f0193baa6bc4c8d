"""Who won a game: the `outcome` column of `episodes.csv`, read from an episode's final info.

Mini Pommerman is judged by win rate, and a return cannot say who won: at the
800-step limit both agents get -1, the same return as a loss. So the outcome is
taken from what the environment reports on its final step (`learner_id` and
`winners`, see `rl_tp.envs.pommerman.env`), never derived from the return. This
module needs no extra (the recorder imports it on every EnvRunner, whatever the
environment), so it reads the info by its keys alone.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

WIN, LOSS, TIE = "win", "loss", "tie"
OUTCOMES = (WIN, LOSS, TIE)
"""The values of the `outcome` column; empty where the environment reports none."""
UNKNOWN = ""


def pommerman_outcome(info: Mapping[str, Any]) -> str:
    """The learner's side of a finished game: a win when it is among the `winners`, a loss when the opponent is,
    a tie when there is no winner (both died on the same step, or the step limit was reached)."""
    winners = info.get("winners")
    if not winners:
        return TIE
    return WIN if info["learner_id"] in winners else LOSS


def episode_outcome(final_info: Mapping[str, Any] | None) -> str:
    """`win` / `loss` / `tie` from the info of an episode's last step, or `""` where it says nothing about a result.

    A finished Mini Pommerman game's info carries both `learner_id` and
    `result`; every other environment's (and an unfinished game's) lacks one of them.
    """
    if not final_info or "learner_id" not in final_info or "result" not in final_info:
        return UNKNOWN
    return pommerman_outcome(final_info)
