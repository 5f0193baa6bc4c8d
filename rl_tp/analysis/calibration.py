"""Calibration of the TP head: predicted closeness to the end against the true fraction elapsed.

At step i (0 at reset) of an episode of T steps the true fraction of the
episode elapsed is i / T, the TP target `min(1, i/N)` with N = T. A
well-trained head lies on the diagonal; the paper's head, trained towards the
*mean* length N, flattens out for episodes much shorter or longer than N.
Steps are pooled over the rolled-out episodes into equal-width bins, and over
seeds: one seed's head can be collapsed (a constant prediction) while the
others track the episode, so a study's calibration pools the final
checkpoints of all its TP seeds (`pooled_calibration`) and says how many.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import torch

from rl_tp.analysis.rollout import Agent, EpisodeRollout, make_env, one_torch_thread, play_episode

CALIBRATION_STEPS = 20_000
"""At most this many env steps per checkpoint: no episode starts once they are reached.

A number of episodes alone makes the calibration's cost grow with the game (50 games of MinAtar
Freeway, 2,500 steps each, took 5 minutes per seed); 20,000 steps fill 10 bins with about 2,000
steps each. An episode is never cut short (its fraction elapsed needs its length), and at least
one is always played."""

BINS = 10


# Shaped like curves.Curve (arrays per point, a spread, a count), so `duplicates` pairs the two;
# they stay apart because a bin of steps pooled over episodes, with its step count, is not a
# line averaged over seeds, and one class for both would blur what each field means.
@dataclass(frozen=True)
class Calibration:
    """Per bin of true fraction elapsed: bin centre, mean and std of the prediction, number of steps; and the
    episodes (with a TP head) and seeds (checkpoints) the steps come from."""

    fraction: np.ndarray
    predicted: np.ndarray
    std: np.ndarray
    counts: np.ndarray
    episodes: int
    seeds: int


def fraction_and_prediction(rollouts: Sequence[EpisodeRollout]) -> tuple[np.ndarray, np.ndarray]:
    """Every step's true fraction of its episode elapsed and its TP prediction, pooled over the rollouts."""
    with_head = [r.tp_predictions for r in rollouts if r.tp_predictions.size]
    if not with_head:
        return np.zeros(0), np.zeros(0)
    fraction = np.concatenate([np.arange(p.size) / p.size for p in with_head])
    return fraction, np.concatenate(with_head)


def calibrate(rollouts: Sequence[EpisodeRollout], bins: int = BINS) -> Calibration:
    """Bin every step's TP prediction by the true fraction of its episode elapsed (the roll-outs of one checkpoint:
    one seed, if any of them has a TP head)."""
    fraction, prediction = fraction_and_prediction(rollouts)
    edges = np.linspace(0.0, 1.0, bins + 1)
    centres = (edges[:-1] + edges[1:]) / 2
    mean, std, counts = np.full(bins, np.nan), np.full(bins, np.nan), np.zeros(bins, dtype=int)
    if fraction.size:
        index = np.clip(np.digitize(fraction, edges) - 1, 0, bins - 1)
        for b in range(bins):
            values = prediction[index == b]
            counts[b] = values.size
            if values.size:
                mean[b], std[b] = values.mean(), values.std()
    episodes = sum(1 for r in rollouts if r.tp_predictions.size)
    return Calibration(centres, mean, std, counts, episodes, int(episodes > 0))


def pooled_calibration(per_seed: Sequence[Sequence[EpisodeRollout]], bins: int = BINS) -> Calibration:
    """One calibration of every step of every seed's roll-outs (`per_seed`: one checkpoint's each).

    Each seed's episodes count alike, so one collapsed seed shows as spread, not as the whole
    picture; `seeds` counts the seeds whose roll-outs have a TP head.
    """
    pooled = calibrate([rollout for rollouts in per_seed for rollout in rollouts], bins)
    return replace(pooled, seeds=sum(1 for rollouts in per_seed if any(r.tp_predictions.size for r in rollouts)))


def within_budget(
    play_one: Callable[[int], EpisodeRollout], episodes: int, max_steps: int = CALIBRATION_STEPS
) -> list[EpisodeRollout]:
    """`play_one(0)`, `play_one(1)`, ... until `episodes` episodes or `max_steps` env steps, whichever comes first.

    The step budget is checked between episodes, so the last one ends as it would (its length is the
    calibration's T) and the total exceeds `max_steps` by less than that episode; the first is always played.
    """
    rollouts: list[EpisodeRollout] = []
    steps = 0
    while len(rollouts) < episodes and (not rollouts or steps < max_steps):
        rollouts.append(play_one(len(rollouts)))
        steps += rollouts[-1].length
    return rollouts


def calibration_rollouts(
    agent: Agent, episodes: int, max_steps: int = CALIBRATION_STEPS, explore: bool = False, seed: int = 0
) -> list[EpisodeRollout]:
    """The checkpoint's calibration episodes: `rollout.play`'s (seeded `seed`, `seed+1`, ...; one torch thread),
    stopped by `within_budget`, so a game of long episodes plays fewer of them."""
    env = make_env(agent, render=False)
    try:
        with one_torch_thread():
            torch.manual_seed(seed)
            return within_budget(lambda i: play_episode(agent, env, explore, seed + i, False), episodes, max_steps)
    finally:
        env.close()
