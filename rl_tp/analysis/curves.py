"""Learning curves: each trial's moving average, and the mean +- std over seeds.

`episodes.csv` stamps every episode with the env steps sampled by the end of
the iteration it was reported in, so several episodes share a step count.
Against env steps a trial's curve therefore keeps the last smoothed value per
step count (the moving average as it stood at the end of that iteration).
Seeds are averaged only where all of them have data: on a common grid of env
steps (linear interpolation), or over the episodes every seed has played.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd

from rl_tp.analysis.stats import moving_average

Axis = Literal["env_steps", "episode"]
GRID_POINTS = 200


@dataclass(frozen=True)
class Curve:
    """x and y of one line (a trial's, or the seed mean with its std)."""

    x: np.ndarray
    y: np.ndarray
    std: np.ndarray
    seeds: int


def smoothed(trial_episodes: pd.DataFrame, window: int, column: str = "episode_return") -> pd.DataFrame:
    """The trial's episodes (in order) with a `smoothed` column, the moving average of `column` (returns, or a
    0/1 column such as wins, whose moving average is a rate)."""
    frame = trial_episodes.sort_values("episode").copy()
    frame["smoothed"] = moving_average(frame[column].to_numpy(), window)
    return frame


def trial_curve(trial_episodes: pd.DataFrame, window: int, axis: Axis, column: str = "episode_return") -> Curve:
    """One trial's moving-average curve of `column` against env steps or episodes."""
    frame = smoothed(trial_episodes, window, column)
    if axis == "env_steps":
        frame = frame.dropna(subset=["env_steps"]).groupby("env_steps", sort=True).last().reset_index()
    x, y = frame[axis].to_numpy(dtype=float), frame["smoothed"].to_numpy(dtype=float)
    return Curve(x, y, np.zeros_like(y), 1)


def mean_over_seeds(curves: list[Curve], axis: Axis, points: int = GRID_POINTS) -> Curve:
    """Mean and std of trial curves where every one of them has data (empty if they do not overlap)."""
    curves = [c for c in curves if c.x.size]
    if not curves:
        return Curve(np.array([]), np.array([]), np.array([]), 0)
    if len(curves) == 1:
        return Curve(curves[0].x, curves[0].y, np.full_like(curves[0].y, np.nan), 1)
    start, stop = max(c.x.min() for c in curves), min(c.x.max() for c in curves)
    if stop < start:
        return Curve(np.array([]), np.array([]), np.array([]), len(curves))
    if axis == "episode":
        grid = np.arange(start, stop + 1, dtype=float)
    else:
        grid = np.linspace(start, stop, points) if stop > start else np.array([start])
    stacked = np.stack([np.interp(grid, c.x, c.y) for c in curves])
    return Curve(grid, stacked.mean(axis=0), stacked.std(axis=0, ddof=1), len(curves))


def group_curve(episodes: pd.DataFrame, window: int, axis: Axis, column: str = "episode_return") -> Curve:
    """The seed-mean curve of `column` for a group of trials (one setting and coefficient)."""
    return mean_over_seeds([trial_curve(t, window, axis, column) for _, t in episodes.groupby("trial")], axis)
