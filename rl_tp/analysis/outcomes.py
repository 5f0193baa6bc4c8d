"""Win rates: Mini Pommerman studies judged the paper's way, by the share of games won.

A game's return cannot say who won (a loss and a game that hit the 800-step
limit both pay -1), so these tables use `episodes.csv`'s `outcome` column
(`rl_tp.recording.outcomes`: win / loss / tie from the final step's info).
Only episodes with an outcome count ("games"); a study without any is not
scored here at all.

Per trial, the win rate is the same trailing moving average as the return
curves (`curves`), taken over a 0/1 win indicator, so with a window of W games
it is the share of the last W games won (a running share over the first W-1).
Scores per trial: the win-rate curve's AUC against env steps (its mean
height, as `stats.area_under_curve`), the env steps until it first reaches 50%
and 80% and the study's own target (`report.win_rate_target` in the study
file, `Study.reporting`; counted only once a full window of games is behind
it: a share of a handful of games is not a win rate; NaN if never), the final
win rate and the final win / loss / tie split (the share of each over the last
10% of games, as `stats.final_performance`). Per arm (setting and TP
coefficient): mean +- std over seeds with a bootstrap interval, TP minus the
setting's baseline with a bootstrap interval and Welch's p (`stats.estimates`),
and, for the final win rate and the AUC, the probability that a TP seed beats a
baseline seed (`stats.probability_of_improvement`) with a bootstrap interval.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from rl_tp.analysis import stats
from rl_tp.analysis.curves import Axis, Curve, group_curve, smoothed, trial_curve
from rl_tp.analysis.study import GROUP_KEYS, Study
from rl_tp.recording.outcomes import OUTCOMES, WIN
from rl_tp.recording.tables import OUTCOME

WIN_RATE_THRESHOLDS = (0.5, 0.8)
"""Win rates whose first crossing every win-rate table scores; a study's `report.win_rate_target` is added."""
RATE_METRICS = ("final_win_rate", "final_loss_rate", "final_tie_rate", "win_rate_auc")
IMPROVEMENT_METRICS = ("final_win_rate", "win_rate_auc")
"""Scores where higher is better for certain, so "TP beats the baseline" has one meaning."""
STEPS_PREFIX = "steps_to_win_rate_"
REACHED_PREFIX = "reached_win_rate_"


def percent(threshold: float) -> str:
    """`50` for 0.5, `62.5` for 0.625: a win rate as the column names and labels write it."""
    return f"{threshold * 100:g}"


def steps_column(threshold: float) -> str:
    """`steps_to_win_rate_50` for 0.5: the per-trial score's column name."""
    return STEPS_PREFIX + percent(threshold)


def reached_column(threshold: float) -> str:
    """`reached_win_rate_50` for 0.5: the summary's column saying how many seeds got there ("2/3")."""
    return REACHED_PREFIX + percent(threshold)


def win_rate_thresholds(target: float | None = None) -> tuple[float, ...]:
    """The win rates whose first crossing is scored: 50%, 80% and `target` (a study's own), in order."""
    return tuple(sorted(set(WIN_RATE_THRESHOLDS) | ({target} if target is not None else set())))


def scored_thresholds(table: pd.DataFrame) -> tuple[float, ...]:
    """The win rates a table of `trial_outcome_scores` or `summarize_outcomes` scores, read from its columns.

    The tables carry them in their column names, so a table says itself which targets it holds.
    """
    found = set()
    for column in map(str, table.columns):
        for prefix in (STEPS_PREFIX, REACHED_PREFIX):
            if column.startswith(prefix):
                try:
                    found.add(float(column.removeprefix(prefix)) / 100)
                except ValueError:
                    pass  # `steps_to_win_rate_50_mean`: an estimate's column, not a threshold's.
    return tuple(sorted(found))


def win_rate_metrics(thresholds: tuple[float, ...]) -> tuple[str, ...]:
    """Every per-trial score of a win-rate table that scores `thresholds`."""
    return RATE_METRICS + tuple(steps_column(threshold) for threshold in thresholds)


def has_outcomes(episodes: pd.DataFrame) -> bool:
    """Whether any episode of the table (a study's, or a trial's) has an outcome."""
    return bool(episodes[OUTCOME].isin(OUTCOMES).any())


def games(episodes: pd.DataFrame) -> pd.DataFrame:
    """The episodes with an outcome, each with 0/1 columns `win`, `loss` and `tie` (their moving averages are rates).

    Episode numbers and env steps are kept as they are, so curves line up with the return curves.
    """
    frame = episodes[episodes[OUTCOME].isin(OUTCOMES)].copy()
    for outcome in OUTCOMES:
        frame[outcome] = (frame[OUTCOME] == outcome).astype(float)
    return frame


def trial_rate_curve(trial_episodes: pd.DataFrame, window: int, axis: Axis, outcome: str = WIN) -> Curve:
    """One trial's `window`-game moving share of `outcome` (win / loss / tie) against env steps or episodes."""
    return trial_curve(games(trial_episodes), window, axis, outcome)


def group_rate_curve(episodes: pd.DataFrame, window: int, axis: Axis, outcome: str = WIN) -> Curve:
    """Mean +- std over the seeds of a group (one setting and coefficient) of their `outcome` rate curves."""
    return group_curve(games(episodes), window, axis, outcome)


def steps_to_win_rate(trial_games: pd.DataFrame, window: int, threshold: float) -> float | None:
    """Env steps until the trial's win rate over a full window of `window` games first reaches `threshold`;
    None if never.

    `trial_games` is `games(...)` of one trial.
    """
    frame = smoothed(trial_games, window, WIN).iloc[window - 1 :]
    reached = stats.steps_to_threshold(frame["env_steps"], frame["smoothed"], threshold)
    return reached if np.isfinite(reached) else None


def trial_outcome_scores(study: Study, window: int, target: float | None = None) -> pd.DataFrame:
    """One row per trial that has games: the number of games, the final win / loss / tie shares, AUC and
    steps to 50%, 80% and `target` (None: the study file's `report.win_rate_target`, if it has one).

    Empty for a study whose episodes carry no outcome.
    """
    thresholds = win_rate_thresholds(target if target is not None else study.reporting.win_rate_target)
    rows = []
    for _, trial in study.trials.iterrows():
        played = games(study.episodes[study.episodes["trial"] == trial["trial"]]).sort_values("episode")
        if played.empty:
            continue
        by_step = trial_curve(played, window, "env_steps", WIN)
        row = {k: trial[k] for k in ["trial", *GROUP_KEYS, "seed"]}
        row["games"] = len(played)
        row.update({f"final_{outcome}_rate": stats.final_performance(played[outcome]) for outcome in OUTCOMES})
        row["win_rate_auc"] = stats.area_under_curve(by_step.x, by_step.y)
        for threshold in thresholds:
            reached = steps_to_win_rate(played, window, threshold)
            row[steps_column(threshold)] = float("nan") if reached is None else reached
        rows.append(row)
    return pd.DataFrame(rows)


def _improvement(
    values: np.ndarray, control: np.ndarray | None, resamples: int, rng: np.random.Generator
) -> dict[str, float]:
    if control is None:
        return {
            "p_improvement": float("nan"),
            "p_improvement_ci_low": float("nan"),
            "p_improvement_ci_high": float("nan"),
        }
    low, high = stats.two_sample_interval(stats.pairwise_improvement, values, control, resamples, rng=rng)
    return {
        "p_improvement": stats.probability_of_improvement(values, control),
        "p_improvement_ci_low": low,
        "p_improvement_ci_high": high,
    }


def summarize_outcomes(scores: pd.DataFrame, resamples: int = stats.BOOTSTRAP_RESAMPLES, seed: int = 0) -> pd.DataFrame:
    """One row per (setting, tp_coeff) of `trial_outcome_scores`: every score over seeds, and TP against the baseline.

    Columns: `win_rate_seeds` (trials with games), `games` (all of theirs),
    `reached_win_rate_50`/`_80` ("2/3": seeds that got there; also for every other
    win rate `scores` has steps to, `scored_thresholds`), and per score
    `<score>_mean/_std/_ci_low/_ci_high/_diff/_diff_ci_low/_diff_ci_high/_p_value`
    (`stats.estimates`); for `IMPROVEMENT_METRICS` also `<score>_p_improvement`
    with its `_ci_low`/`_ci_high`. `seed` fixes the bootstrap's random stream.
    """
    if scores.empty:
        return pd.DataFrame()
    rng = np.random.default_rng(seed)
    thresholds = scored_thresholds(scores)
    rows = []
    for keys, group in scores.groupby(GROUP_KEYS, sort=True):
        baseline = scores[(scores["setting"] == keys[0]) & (scores["tp_coeff"] == 0)]
        is_tp = keys[3] != 0 and len(baseline) > 0
        row = dict(zip(GROUP_KEYS, keys, strict=True), win_rate_seeds=len(group), games=int(group["games"].sum()))
        for threshold in thresholds:
            row[reached_column(threshold)] = f"{int(group[steps_column(threshold)].notna().sum())}/{len(group)}"
        for metric in win_rate_metrics(thresholds):
            values = group[metric].to_numpy(dtype=float)
            control = baseline[metric].to_numpy(dtype=float) if is_tp else None
            row.update(
                {f"{metric}_{name}": value for name, value in stats.estimates(values, control, resamples, rng).items()}
            )
            if metric in IMPROVEMENT_METRICS:
                row.update(
                    {f"{metric}_{name}": value for name, value in _improvement(values, control, resamples, rng).items()}
                )
        rows.append(row)
    return pd.DataFrame(rows)


def study_win_rates(
    study: Study, window: int, resamples: int = stats.BOOTSTRAP_RESAMPLES, seed: int = 0, target: float | None = None
) -> pd.DataFrame:
    """`summarize_outcomes(trial_outcome_scores(study, window, target))`: the study's win-rate table (empty
    without outcomes)."""
    return summarize_outcomes(trial_outcome_scores(study, window, target), resamples, seed)
