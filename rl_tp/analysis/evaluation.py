"""What `rl-tp evaluate` measures and prints about a checkpoint's games.

Mean +- std of the return and of the episode length, and for Pommerman
(whose infos carry `learner_id`) the learner's win / loss / tie rates: a win
when it is among the `winners`, a loss when the opponent is, a tie otherwise
(double death or the step limit): the rule of `episodes.csv`'s `outcome`
column (`rl_tp.recording.outcomes`), so evaluation and training agree.

An evaluation is a set of *settings*, (opponent, mode) pairs, each played
over the same seeds: a Mini Pommerman agent is judged against opponents it
may not have trained against (the opponent is an env-config key, replaced
here), greedily and sampling from its policy.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rl_tp.analysis.defaults import GREEDY, MODES, SAMPLED
from rl_tp.analysis.errors import AnalysisError
from rl_tp.analysis.rollout import Agent, EpisodeRollout, make_env, play
from rl_tp.envs import POMMERMAN_ENV_ID
from rl_tp.recording.code_record import rl_tp_commit
from rl_tp.recording.outcomes import OUTCOMES, pommerman_outcome

DEFAULT_GAMES = 200
"""Episodes per setting on Mini Pommerman: a rate from 200 games has a standard error of at most 3.5 points."""
DEFAULT_EPISODES = 5
"""Episodes per setting elsewhere, where the return of a few says enough for a look."""


@dataclass
class Evaluation:
    """One setting's games: the opponent (None off Mini Pommerman), the mode and the roll-outs."""

    opponent: str | None
    mode: str
    rollouts: list[EpisodeRollout]


def default_episodes(agent: Agent) -> int:
    return DEFAULT_GAMES if agent.env_id == POMMERMAN_ENV_ID else DEFAULT_EPISODES


def trained_opponent(agent: Agent) -> str | None:
    """The opponent the agent trained against (the env's default where its config names none); None off Pommerman."""
    if agent.env_id != POMMERMAN_ENV_ID:
        return None
    env = make_env(agent, render=False)
    try:
        return env.unwrapped.opponent_name
    finally:
        env.close()


def with_opponent(agent: Agent, opponent: str) -> Agent:
    """The agent, unchanged but for the env config's `opponent`; a one-line error off Pommerman or for an
    unknown name."""
    if agent.env_id != POMMERMAN_ENV_ID:
        raise AnalysisError(
            "--opponent",
            f"only Mini Pommerman ({POMMERMAN_ENV_ID}) has opponents; this checkpoint plays {agent.env_id}",
        )
    from rl_tp.envs.pommerman.agents import OPPONENTS

    if opponent not in OPPONENTS:
        raise AnalysisError("--opponent", f"unknown opponent '{opponent}'; allowed: {', '.join(sorted(OPPONENTS))}")
    return dataclasses.replace(agent, env_config={**agent.env_config, "opponent": opponent})


def evaluate(
    agent: Agent,
    opponents: Sequence[str] = (),
    modes: Sequence[str] = (GREEDY,),
    episodes: int | None = None,
    seed: int = 0,
    record_first: bool = False,
) -> list[Evaluation]:
    """Play every (opponent, mode) setting over the same seeds (`seed`, `seed+1`, ...), recording the very
    first game if asked.

    No `opponents`: the one the agent trained against. No `episodes`:
    `default_episodes(agent)`. Every mode and opponent name is checked
    before the first game, so a typo costs no games.
    """
    unknown = [mode for mode in modes if mode not in MODES]
    if unknown:
        raise AnalysisError("--mode", f"unknown mode '{unknown[0]}'; allowed: {', '.join(MODES)}")
    agents = [(name, with_opponent(agent, name)) for name in dict.fromkeys(opponents)] or [
        (trained_opponent(agent), agent)
    ]
    count = default_episodes(agent) if episodes is None else episodes
    evaluations: list[Evaluation] = []
    for opponent, playing in agents:
        for mode in dict.fromkeys(modes):
            rollouts = play(
                playing, count, explore=mode == SAMPLED, seed=seed, record_first=record_first and not evaluations
            )
            evaluations.append(Evaluation(opponent, mode, rollouts))
    return evaluations


def statistics(rollouts: Sequence[EpisodeRollout]) -> dict[str, Any]:
    """Return and length statistics, and win / loss / tie rates where every episode is a finished
    Pommerman game (else None)."""
    returns = np.array([r.episode_return for r in rollouts], dtype=float)
    lengths = np.array([r.length for r in rollouts], dtype=float)
    stats: dict[str, Any] = {"episodes": len(rollouts)}
    for name, values in (("return", returns), ("length", lengths)):
        stats.update(
            {
                f"{name}_mean": float(values.mean()),
                f"{name}_std": float(values.std()),
                f"{name}_min": float(values.min()),
                f"{name}_max": float(values.max()),
            }
        )
    outcomes = (
        [pommerman_outcome(r.final_info) for r in rollouts]
        if all("learner_id" in r.final_info for r in rollouts)
        else None
    )
    for name in OUTCOMES:
        stats[f"{name}_rate"] = outcomes.count(name) / len(outcomes) if outcomes else None
    return stats


def evaluation_lines(rollouts: Sequence[EpisodeRollout]) -> list[str]:
    """Human-readable lines: return and length statistics, plus outcome rates for Pommerman."""
    s = statistics(rollouts)
    lines = [
        f"episodes: {s['episodes']}",
        f"return: {s['return_mean']:.3f} ± {s['return_std']:.3f} "
        f"(min {s['return_min']:.3f}, max {s['return_max']:.3f})",
        f"episode length: {s['length_mean']:.1f} ± {s['length_std']:.1f} "
        f"(min {s['length_min']:.0f}, max {s['length_max']:.0f})",
    ]
    if s["win_rate"] is not None:
        lines.append(", ".join(f"{name} rate: {s[f'{name}_rate']:.2f}" for name in OUTCOMES))
    return lines


def setting_header(agent: Agent, evaluation: Evaluation) -> str:
    """`A3C on rl_tp/MiniPommerman-v0 vs static (greedy), TP head: yes`"""
    against = f" vs {evaluation.opponent}" if evaluation.opponent else ""
    tp_head = "yes" if agent.has_tp_head else "no"
    return f"{agent.algorithm} on {agent.env_id}{against} ({evaluation.mode}), TP head: {tp_head}"


def default_record_path(checkpoint: Path) -> Path:
    """`<trial>/evaluation_checkpoint_000004.json`: beside the checkpoint, and not named like one (`checkpoint_*`)."""
    return checkpoint.parent / f"evaluation_{checkpoint.name}.json"


def write_record(path: Path, checkpoint: Path, agent: Agent, evaluations: Sequence[Evaluation], seed: int) -> Path:
    """The evaluation as JSON: the checkpoint, the code that played it, what it was trained on, and one entry of
    `statistics` per setting."""
    record = {
        "checkpoint": str(checkpoint),
        "commit": rl_tp_commit(),
        "algorithm": agent.algorithm,
        "env": agent.env_id,
        "env_config": agent.env_config,
        "tp_head": agent.has_tp_head,
        "seed": seed,
        "settings": [{"opponent": e.opponent, "mode": e.mode, **statistics(e.rollouts)} for e in evaluations],
    }
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(record, indent=2, default=str) + "\n")
    except OSError as error:
        raise AnalysisError(path, f"cannot be written ({error.strerror or error})") from None
    return path
