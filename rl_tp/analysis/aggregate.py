"""Across five or more environments: interquartile mean and performance profiles, with `rliable`.

Following Agarwal et al. (2021), a study over many environments is judged by
the interquartile mean (IQM) of normalised final scores with stratified-
bootstrap confidence intervals, and by performance profiles (the fraction of
runs above each normalised score tau), not by per-game wins. Scores are
min-max normalised per environment over the study's own trials (0 = the worst
final return any trial reached there, 1 = the best), since the study carries
no reference (random / human) scores. Each arm needs the same number of runs
in every environment, so arms are cut to their smallest seed count.

`benchmarks/learning.py --study` reports a study over several games the same
way, with reference scores instead of the min-max range:
`reference_normalised_scores` (0 = random play, or a return of 0; 1 = the
baseline's mean final return in that game), `task_matrices`, `iqm_estimates`
and `probability_of_improvement_estimate` (rliable's: the per-game probability
that a run of X beats a run of Y, averaged over games).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

from rl_tp._extras import require

require("analysis")

import numpy as np  # noqa: E402
import pandas as pd
from matplotlib.figure import Figure
from rliable import library as rly
from rliable import metrics, plot_utils

from rl_tp.analysis.figures import BASELINE_COLOR, DPI, coefficient_color, coefficient_label

MIN_ENVIRONMENTS = 5
AGGREGATE_RESAMPLES = 2000
TAU_POINTS = 51


def normalised_scores(scores: pd.DataFrame) -> tuple[dict[str, np.ndarray], list[str]]:
    """Arm label -> (runs x environments) matrix of min-max normalised final returns, and the environments.

    `scores` is `summary.trial_scores(...)`. Only environments every arm has data for are kept.
    """
    frame = scores.dropna(subset=["final_return"]).copy()
    low = frame.groupby("environment")["final_return"].transform("min")
    span = (frame.groupby("environment")["final_return"].transform("max") - low).replace(0, 1.0)
    frame["normalised"] = (frame["final_return"] - low) / span
    tp_coeffs = sorted(c for c in frame["tp_coeff"].unique() if c != 0)
    frame["arm"] = [
        coefficient_label(a, c, tp_coeffs) for a, c in zip(frame["algorithm"], frame["tp_coeff"], strict=True)
    ]
    environments = (
        sorted(set.intersection(*(set(g["environment"]) for _, g in frame.groupby("arm")))) if len(frame) else []
    )
    matrices = {}
    for arm, group in frame[frame["environment"].isin(environments)].groupby("arm"):
        per_env = [group.loc[group["environment"] == env, "normalised"].to_numpy() for env in environments]
        runs = min(len(v) for v in per_env)
        matrices[arm] = np.stack([v[:runs] for v in per_env], axis=1)
    return matrices, environments


def _iqm(scores: np.ndarray) -> np.ndarray:
    """rliable's IQM (the 25% trimmed mean over all runs and tasks) as the vector its bootstrap wants."""
    return np.array([metrics.aggregate_iqm(scores)])


@contextmanager
def _seeded_rliable(seed: int) -> Iterator[None]:
    """Seed NumPy's global generator for one rliable call, and restore it after.

    rliable 1.2's bootstraps draw their resamples from the global generator, not from the
    `random_state` they hand to arch: without this the same study gave intervals that differed in
    their second decimal from run to run. rliable also still passes arch the deprecated
    `random_state`, whose warning is silenced here.
    """
    global_state = np.random.get_state()
    np.random.seed(seed)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", category=FutureWarning, module="arch")
            yield
    finally:
        np.random.set_state(global_state)


def _interval_estimates(score_dict: dict, func, resamples: int, seed: int) -> tuple[dict, dict]:
    """rliable's stratified-bootstrap point estimates and 95% intervals, seeded (a pair of matrices: independent)."""
    with _seeded_rliable(seed):
        return rly.get_interval_estimates(score_dict, func, reps=resamples, random_state=np.random.RandomState(seed))


def reference_normalised_scores(
    scores: pd.DataFrame, zero: Mapping[str, float], one: Mapping[str, float], by: str = "setting"
) -> pd.DataFrame:
    """`scores` with a `normalised` column: (final return - zero) / (one - zero), per value of `by`.

    `zero` and `one` map each value of `by` (a setting, i.e. a game) to its reference returns, e.g.
    random play and the baseline's mean final return. Rows whose `by` value has no pair of references
    with one > zero get NaN (no scale to normalise by there).
    """
    frame = scores.copy()
    low = frame[by].map(lambda key: zero.get(key, np.nan)).astype(float)
    high = frame[by].map(lambda key: one.get(key, np.nan)).astype(float)
    span = (high - low).where(high > low)
    frame["normalised"] = (frame["final_return"].astype(float) - low) / span
    return frame


def task_matrices(
    frame: pd.DataFrame, column: str, by: str = "setting", arm: str = "tp_coeff"
) -> tuple[dict[Any, np.ndarray], list[str]]:
    """Arm -> (runs x tasks) matrix of `column`, and the tasks (values of `by`) that every arm has.

    Rows without a finite `column` are left out. rliable needs the same number of runs in every task,
    so each arm is cut to its smallest count over the tasks (its lowest seeds, when `seed` is a column).
    """
    values = frame[np.isfinite(frame[column].astype(float))]
    if "seed" in values:
        values = values.sort_values([arm, by, "seed"], kind="stable")
    arms = sorted(values[arm].unique())
    tasks = sorted(set.intersection(*(set(values.loc[values[arm] == a, by]) for a in arms))) if arms else []
    matrices = {}
    for key in arms if tasks else []:
        mine = values[values[arm] == key]
        per_task = [mine.loc[mine[by] == task, column].to_numpy(dtype=float) for task in tasks]
        runs = min(len(v) for v in per_task)
        matrices[key] = np.stack([v[:runs] for v in per_task], axis=1)
    return matrices, tasks


def iqm_estimates(
    matrices: Mapping[Any, np.ndarray], resamples: int = AGGREGATE_RESAMPLES, seed: int = 0
) -> dict[Any, tuple[float, float, float]]:
    """Per arm: rliable's IQM over its (runs x tasks) matrix, with the 95% stratified-bootstrap interval."""
    points, intervals = _interval_estimates(dict(matrices), _iqm, resamples, seed)
    return {arm: (float(points[arm][0]), *map(float, intervals[arm][:, 0])) for arm in matrices}


def probability_of_improvement_estimate(
    scores_x: np.ndarray, scores_y: np.ndarray, resamples: int = AGGREGATE_RESAMPLES, seed: int = 0
) -> tuple[float, float, float]:
    """rliable's probability of improvement of X over Y, with its 95% stratified-bootstrap interval.

    Both are (runs x tasks) matrices over the same tasks. Per task, the chance that a run of X
    scores higher than a run of Y, ties counted half (`stats.probability_of_improvement`); the
    point is its mean over tasks, the interval resamples each arm's runs within each task.
    """
    improvement = lambda x, y: np.array([metrics.probability_of_improvement(x, y)])  # noqa: E731
    points, intervals = _interval_estimates({"x,y": (scores_x, scores_y)}, improvement, resamples, seed)
    return float(points["x,y"][0]), *map(float, intervals["x,y"][:, 0])


def _arm_colors(scores: pd.DataFrame, arms: list[str]) -> dict[str, str]:
    tp_coeffs = sorted(c for c in scores["tp_coeff"].unique() if c != 0)
    colors = {}
    for algorithm, coeff in scores[["algorithm", "tp_coeff"]].drop_duplicates().itertuples(index=False):
        colors[coefficient_label(algorithm, coeff, tp_coeffs)] = (
            BASELINE_COLOR if coeff == 0 else coefficient_color(coeff, tp_coeffs)
        )
    return {arm: colors[arm] for arm in arms}


def aggregate_figure(scores: pd.DataFrame, resamples: int = AGGREGATE_RESAMPLES, seed: int = 0) -> Figure:
    """IQM with 95% stratified-bootstrap intervals (left) and performance profiles (right).

    Both bootstraps are seeded with `seed` (`_seeded_rliable`).
    """
    matrices, environments = normalised_scores(scores)
    if len(environments) < MIN_ENVIRONMENTS:
        raise ValueError(f"aggregate metrics need at least {MIN_ENVIRONMENTS} environments, got {len(environments)}")
    arms = sorted(matrices)
    colors = _arm_colors(scores, arms)
    taus = np.linspace(0.0, 1.0, TAU_POINTS)
    points, intervals = _interval_estimates(matrices, _iqm, resamples, seed)
    with _seeded_rliable(seed):
        profiles, profile_cis = rly.create_performance_profile(matrices, taus, reps=resamples)

    figure = Figure(figsize=(10, 3.6), dpi=DPI, layout="constrained")
    left, right = figure.subplots(1, 2)
    for row, arm in enumerate(arms):
        low, high = intervals[arm][:, 0]
        left.barh(row, high - low, left=low, height=0.5, color=colors[arm], alpha=0.6)
        left.vlines(points[arm][0], row - 0.25, row + 0.25, color="black")
    left.set(
        yticks=range(len(arms)),
        yticklabels=arms,
        xlabel="IQM of normalised final return (95% stratified bootstrap CI)",
        title=f"{len(environments)} environments, {min(m.shape[0] for m in matrices.values())} runs per arm in each",
    )
    plot_utils.plot_performance_profiles(
        profiles,
        taus,
        performance_profile_cis=profile_cis,
        colors=colors,
        ax=right,
        xlabel="normalised final return τ",
        ylabel="fraction of runs with score > τ",
        labelsize="medium",
        ticklabelsize="medium",
    )
    right.legend(right.get_lines()[: len(profiles)], list(profiles), fontsize=8)
    figure.suptitle("Aggregate over environments (rliable)", fontsize=10)
    return figure
