"""Scoring one setting of a study for `benchmarks/learning.py --study`: per arm and per seed, into a JSON.

A setting (one environment and algorithm) is reported by win rate when its games have a winner
(Mini Pommerman, `rl_tp.analysis.outcomes`), else by episode return (`rl_tp.analysis.summary`):
per arm the summary's figures, per seed its curve thinned to about `CURVE_POINTS` points and, for
a TP seed, its TP head's calibration on the final checkpoint (and, asked for, every seed's final
checkpoint played frozen: `learning_frozen`). The aggregate over several
settings is `learning_games`, which builds on the per-seed records made here.
"""

from __future__ import annotations

import argparse
import json
import math
from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd
from benchlib import emit, versions
from learning_frozen import FROZEN_PLAY_SEED, frozen_figures, frozen_text, stored_or_played, with_frozen_play

from rl_tp.analysis import outcomes, stats
from rl_tp.analysis.curves import smoothed
from rl_tp.analysis.study import Study
from rl_tp.analysis.summary import summarize

REPO = Path(__file__).resolve().parents[1]
WIN_RATE_WINDOW = 500
"""Games in the win-rate moving average (the paper's 5,000 is for runs of millions of games)."""
TARGET_WIN_RATE = 0.6
CURVE_POINTS = 100
CALIBRATION_EPISODES = 50
"""Games each TP seed's final checkpoint plays (sampled actions, as in training) to calibrate its TP head, or fewer:
none starts past `CALIBRATION_STEPS` env steps (rl_tp/analysis/calibration.py)."""
IMPROVEMENT_SEED = 0
"""The bootstrap seed of a one-setting report's P(improvement) intervals (a study of several seeds each setting
apart, `learning_games.setting_seeds`)."""
CALIBRATION_FILE = "tp_calibration.json"
"""A trial folder's stored calibration (`benchmarks/study_archive.py` writes it), read in place of a checkpoint."""


def fmt(value, pattern: str) -> str:
    """`value` formatted by `pattern`, `-` where it is missing."""
    return "-" if value is None else pattern.format(value)


def number(value) -> float | None:
    """`value` as a float, or None where it is missing or not finite (JSON has no NaN)."""
    return float(value) if value is not None and math.isfinite(float(value)) else None


def _curve(trial_episodes: pd.DataFrame, window: int, column: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The trial's moving average of `column` from its first full window, and that curve thinned to ~CURVE_POINTS."""
    curve = smoothed(trial_episodes, window, column).iloc[window - 1 :]
    return curve, curve.iloc[:: max(1, len(curve) // CURVE_POINTS)]


def _win_rate_seed(trial_games: pd.DataFrame, score: pd.Series, window: int, target: float) -> dict:
    """One seed's figures and its win-rate curve, thinned to about CURVE_POINTS points."""
    curve, points = _curve(trial_games, window, outcomes.WIN)
    steps = outcomes.steps_column(target)
    return {
        "tp_coeff": float(score["tp_coeff"]), "seed": int(score["seed"]), "games": int(score["games"]),
        "final_win_rate": number(score["final_win_rate"]), "final_loss_rate": number(score["final_loss_rate"]),
        "final_tie_rate": number(score["final_tie_rate"]), "win_rate_auc": number(score["win_rate_auc"]),
        steps: number(score[steps]),
        "max_win_rate": number(curve["smoothed"].max()) if len(curve) else None,
        "curve": {"env_steps": points["env_steps"].tolist(), "episode": points["episode"].tolist(),
                  "win_rate": [round(float(v), 4) for v in points["smoothed"]]},
    }  # fmt: skip


def tp_head_calibration(checkpoint: Path, episodes: int, seed: int = 0) -> dict:
    """How the TP head of `checkpoint` tracks the true fraction of the episode elapsed, over `episodes` games.

    The games use sampled actions, the policy as it trained, and stop early at `CALIBRATION_STEPS` env
    steps (`calibration_rollouts`: no game starts past them), so that a game of long episodes costs no
    more than one of short ones; `episodes` in the record is the number played, `max_env_steps` the bound.
    `corr_with_fraction_elapsed` is the Pearson correlation over all steps: 0 for a head that predicts
    one value whatever the state.
    """
    # Playing a checkpoint imports torch and RLlib: here, so that a report without one (or a refusal) does not.
    from rl_tp.analysis.calibration import CALIBRATION_STEPS, calibrate, calibration_rollouts, fraction_and_prediction
    from rl_tp.analysis.rollout import restore

    rollouts = calibration_rollouts(restore(checkpoint), episodes, CALIBRATION_STEPS, explore=True, seed=seed)
    calibration = calibrate(rollouts)
    fraction, prediction = fraction_and_prediction(rollouts)
    spread = float(prediction.std())
    return {
        "checkpoint": checkpoint.name,
        "episodes": len(rollouts),
        "max_env_steps": CALIBRATION_STEPS,
        "steps": int(prediction.size),
        "mean_episode_length": float(np.mean([r.length for r in rollouts])),
        "prediction_mean": float(prediction.mean()),
        "prediction_std": spread,
        "corr_with_fraction_elapsed": float(np.corrcoef(fraction, prediction)[0, 1]) if spread > 0 else 0.0,
        "bins": {
            "fraction_elapsed": [round(float(v), 3) for v in calibration.fraction],
            "predicted_mean": [None if np.isnan(v) else round(float(v), 4) for v in calibration.predicted],
            "steps": [int(v) for v in calibration.counts],
        },
    }


def study_path(study_file: Path) -> str:
    """The study file as the JSON names it: relative to the checkout when it lies inside it."""
    return str(study_file.relative_to(REPO)) if study_file.is_relative_to(REPO) else str(study_file)


def _with_calibration(record: dict, study: Study, trial: str, episodes: int) -> dict:
    """`record` with the TP head's calibration on the trial's final checkpoint (none for a baseline, or none asked).

    A trial carried by `benchmarks/study_archive.py` has no checkpoint but the calibration computed on it
    before it was archived (`CALIBRATION_FILE`, with its own number of games), which is read instead.
    """
    if record["tp_coeff"] == 0 or episodes <= 0:
        return record
    found = stored_or_played(study, trial, CALIBRATION_FILE, partial(tp_head_calibration, episodes=episodes))
    return record if found is None else record | {"tp_calibration": found}


def return_seed(
    study: Study, score: pd.Series, window: int, calibration_episodes: int, frozen_episodes: int = 0
) -> dict:
    """One seed's figures and its return curve, thinned to about CURVE_POINTS points (and its TP head's calibration,
    and its final checkpoint's frozen play where stored or asked for)."""
    episodes = study.episodes[study.episodes["trial"] == score["trial"]]
    curve, points = _curve(episodes, window, "episode_return")
    record = {
        "tp_coeff": float(score["tp_coeff"]), "seed": int(score["seed"]), "episodes": int(score["episodes"]),
        "final_return": number(score["final_return"]), "auc": number(score["auc"]),
        "threshold": float(score["threshold"]), "steps_to_threshold": number(score["steps_to_threshold"]),
        "max_return": number(curve["smoothed"].max()) if len(curve) else None,
        "curve": {"env_steps": points["env_steps"].tolist(), "episode": points["episode"].tolist(),
                  "return": [round(float(v), 3) for v in points["smoothed"]]},
    }  # fmt: skip
    record = with_frozen_play(record, study, score["trial"], frozen_episodes)
    return _with_calibration(record, study, score["trial"], calibration_episodes)


def return_figures(row: pd.Series, mine: list[dict], baseline: list[dict]) -> dict:
    """An arm's summary figures (final return, AUC, steps to threshold); for TP, P(improvement) over the baseline."""
    figures = {key: number(row[key]) for key in row.index if key.startswith(("final_return", "auc", "steps_to"))}
    if row["tp_coeff"] != 0:
        for metric in ("final_return", "auc"):
            figures[f"{metric}_p_improvement"] = stats.probability_of_improvement(
                [s[metric] for s in mine], [s[metric] for s in baseline]
            )
    return figures


def with_improvement_intervals(figures: dict, mine: list[dict], baseline: list[dict], rng: np.random.Generator) -> dict:
    """A TP arm's figures with the 95% bootstrap interval of its P(improvement) on final return and AUC (arms
    resampled independently, drawn from `rng` in that order)."""
    for metric in ("final_return", "auc"):
        low, high = stats.two_sample_interval(
            stats.pairwise_improvement, [s[metric] for s in mine], [s[metric] for s in baseline], rng=rng
        )
        figures[f"{metric}_p_improvement_ci_low"] = number(low)
        figures[f"{metric}_p_improvement_ci_high"] = number(high)
    return figures


def arm_config(
    row: pd.Series, name: str, study_file: Path, seeds: int, window: int, setting: dict | None = None
) -> dict:
    """What an arm of a return report is: its study (and `setting`, in a study of several), TP coefficient,
    seeds, window, threshold and verdict."""
    return {
        "study": name, "study_file": study_path(study_file), **(setting or {}), "tp_coeff": float(row["tp_coeff"]),
        "seeds": seeds, "window_episodes": window, "threshold": float(row["threshold"]),
        "reached_threshold": row["reached_threshold"], "verdict": row["verdict"],
    }  # fmt: skip


def return_report(
    study: Study, scores: pd.DataFrame, name: str, study_file: Path, window: int, args: argparse.Namespace
) -> None:
    """Report a study of one setting by episode return: per arm the summary's figures, per seed its return curve."""
    package_versions = versions(["ray", "torch"])
    seeds = [
        return_seed(study, score, window, args.calibration_episodes, args.frozen_episodes)
        for _, score in scores.iterrows()
    ]
    baseline = [s for s in seeds if s["tp_coeff"] == 0]
    arms = []
    rng, frozen_rng = np.random.default_rng(IMPROVEMENT_SEED), np.random.default_rng(FROZEN_PLAY_SEED)
    for _, row in summarize(scores).iterrows():
        mine = [s for s in seeds if s["tp_coeff"] == float(row["tp_coeff"])]
        config = arm_config(row, name, study_file, len(mine), window)
        figures = return_figures(row, mine, baseline)
        if row["tp_coeff"] != 0:
            figures = with_improvement_intervals(figures, mine, baseline, rng)
        frozen = frozen_figures(mine, baseline if row["tp_coeff"] != 0 else [], frozen_rng)
        figures |= {key: value if isinstance(value, int) else number(value) for key, value in frozen.items()}
        arms.append(emit("learning_return", config, figures, package_versions))
    out = write_results(args, name, study, window_episodes=window, arms=arms, seeds=seeds)
    print(f"\n{'tp':>4} {'seed':>4} {'episodes':>8} {'final return':>12} {'max return':>10} {'steps to thr.':>13} "
          f"{'AUC':>8} {'frozen: greedy / sampled':>24} "
          f"{'TP head: mean, std, corr(fraction elapsed)':>44}")  # fmt: skip
    for s in seeds:
        print(
            f"{s['tp_coeff']:>4} {s['seed']:>4} {s['episodes']:>8} {s['final_return']:>12.2f} "
            f"{s['max_return'] or 0:>10.2f} {fmt(s['steps_to_threshold'], '{:,.0f}'):>13} {s['auc']:>8.2f} "
            f"{frozen_text(s):>24} {_calibration_text(s.get('tp_calibration'))}"
        )
    print(f"per-seed curves and figures: {out}")


def win_rate_report(study: Study, name: str, study_file: Path, args: argparse.Namespace) -> None:
    """Report a study of games with a winner by win rate: per arm the outcome summary, per seed its curve."""
    window = args.window or study.reporting.window or WIN_RATE_WINDOW
    target = args.target if args.target is not None else study.reporting.win_rate_target
    target = TARGET_WIN_RATE if target is None else target
    scores = outcomes.trial_outcome_scores(study, window, target)
    package_versions = versions(["ray", "torch"])
    steps, reached = outcomes.steps_column(target), outcomes.reached_column(target)
    metrics = outcomes.win_rate_metrics(outcomes.scored_thresholds(scores))
    seeds = []
    for _, score in scores.iterrows():
        trial_games = outcomes.games(study.episodes[study.episodes["trial"] == score["trial"]]).sort_values("episode")
        record = _win_rate_seed(trial_games, score, window, target)
        seeds.append(_with_calibration(record, study, score["trial"], args.calibration_episodes))
    arms = []
    for _, row in outcomes.summarize_outcomes(scores).iterrows():
        mine = [s for s in seeds if s["tp_coeff"] == float(row["tp_coeff"])]
        config = {
            "study": name, "study_file": study_path(study_file), "tp_coeff": float(row["tp_coeff"]),
            "seeds": len(mine), "window_games": window, reached: row[reached],
        }  # fmt: skip
        figures = {key: number(row[key]) for key in row.index if key.startswith(metrics)}
        arms.append(emit("learning_win_rate", config, figures, package_versions))
    out = write_results(args, name, study, window_games=window, target_win_rate=target, arms=arms, seeds=seeds)
    print(
        f"\n{'tp':>4} {'seed':>4} {'games':>6} {'final win':>9} {'max win':>8} "
        f"{f'steps to {outcomes.percent(target)}%':>14} {'AUC':>6} {'TP head: mean, std, corr(fraction elapsed)':>44}"
    )
    for s in seeds:
        print(
            f"{s['tp_coeff']:>4} {s['seed']:>4} {s['games']:>6} {s['final_win_rate']:>9.2f} "
            f"{s['max_win_rate'] or 0:>8.2f} {fmt(s[steps], '{:,.0f}'):>14} {s['win_rate_auc']:>6.3f} "
            f"{_calibration_text(s.get('tp_calibration'))}"
        )
    print(f"per-seed curves and figures: {out}")


def _calibration_text(head: dict | None) -> str:
    if not head:
        return ""
    return f"{head['prediction_mean']:>30.2f}, {head['prediction_std']:.3f}, {head['corr_with_fraction_elapsed']:+.2f}"


def trials_code(study: Study) -> dict:
    """What code ran the trials (the study folder's code.json), so a result says which loss and units made it."""
    if study.code:
        return study.code
    return {"note": f"{study.path} has no code.json (run before rl-tp recorded it): the trials' code is unknown"}


def write_results(args: argparse.Namespace, name: str, study: Study, **sections) -> Path:
    """Write `learning_<name>.json` into `--results-dir`: the study, its trials' code and notes, then `sections`."""
    args.results_dir.mkdir(parents=True, exist_ok=True)
    out = args.results_dir / f"learning_{name}.json"
    results = {"study": name, "code": trials_code(study), "notes": study.problems, **sections}
    out.write_text(json.dumps(results, indent=1))
    return out
