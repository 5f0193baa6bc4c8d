"""Everything `python -m rl_tp.analyze` writes, from one loaded study.

The notebook calls the same functions one figure at a time; this module only
strings them together and decides which figures a study calls for (the
sensitivity figure needs a lambda_TP sweep, the aggregate one five or more
environments, the calibration panel a TP checkpoint, the win-rate figure and
table episodes that record who won). The calibration panel pools the final
checkpoints of every TP seed, per coefficient: one checkpoint (a single seed)
can be a collapsed run and misdescribe the study.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from rl_tp.analysis import figures, stats
from rl_tp.analysis.aggregate import MIN_ENVIRONMENTS, aggregate_figure, normalised_scores
from rl_tp.analysis.calibration import Calibration, calibration_rollouts, pooled_calibration
from rl_tp.analysis.defaults import CALIBRATION_EPISODES, DEFAULT_WINDOW
from rl_tp.analysis.errors import AnalysisError
from rl_tp.analysis.outcomes import has_outcomes, study_win_rates
from rl_tp.analysis.rollout import restore
from rl_tp.analysis.study import Study
from rl_tp.analysis.summary import summarize, trial_scores, write_summary

LEARNING_CURVES_PNG = "learning_curves.png"
SENSITIVITY_PNG = "lambda_sensitivity.png"
DIAGNOSTICS_PNG = "tp_diagnostics.png"
AGGREGATE_PNG = "aggregate.png"
WIN_RATE_PNG = "win_rate.png"


@dataclass
class Report:
    """What was written (into `out`), and the summary table."""

    out: Path
    files: list[Path]
    table: pd.DataFrame
    notes: list[str] = field(default_factory=list)


def calibration_checkpoints(study: Study) -> dict[tuple[str, float], list[Path]]:
    """Per (setting, TP coefficient), the newest checkpoint of each of its seeds that has one, by seed."""
    tp = study.trials[(study.trials["tp_coeff"] != 0) & study.trials["checkpoint"].notna()]
    tp = tp.sort_values(["setting", "tp_coeff", "seed"])
    return {
        (setting, coeff): list(group["checkpoint"]) for (setting, coeff), group in tp.groupby(["setting", "tp_coeff"])
    }


def study_calibration(
    study: Study, episodes: int = CALIBRATION_EPISODES, seed: int = 0
) -> dict[str, dict[float, Calibration]]:
    """Per setting and TP coefficient: each seed's final checkpoint plays `episodes` greedy episodes (fewer where
    they would pass `CALIBRATION_STEPS` env steps), and the TP head's calibration pools them all."""
    calibrations: dict[str, dict[float, Calibration]] = {}
    for (setting, coeff), paths in calibration_checkpoints(study).items():
        per_seed = [calibration_rollouts(restore(path), episodes, explore=False, seed=seed) for path in paths]
        calibrations.setdefault(setting, {})[coeff] = pooled_calibration(per_seed)
    return calibrations


def write_report(
    study: Study,
    out: Path,
    window: int = DEFAULT_WINDOW,
    threshold: float | None = None,
    calibration_episodes: int = CALIBRATION_EPISODES,
    resamples: int = stats.BOOTSTRAP_RESAMPLES,
    seed: int = 0,
    win_rate_target: float | None = None,
) -> Report:
    """Write the figures the study calls for, `summary.md` and `summary.csv` into `out`.

    The win rate uses the same `window`, in games (the paper: 5,000 for Pommerman). `threshold`
    and `win_rate_target` None: the study file's (`report:`), else the defaults of `trial_scores`
    and `outcomes.trial_outcome_scores`. `calibration_episodes` are played by each TP seed.
    """
    if study.episodes.empty:
        raise AnalysisError(study.path, "no finished trial has reported an episode yet (nothing to analyse)")
    out.mkdir(parents=True, exist_ok=True)
    scores = trial_scores(study, window, threshold)
    table = summarize(scores, resamples, seed)
    files = [figures.save(figures.learning_curves_figure(study, window), out / LEARNING_CURVES_PNG)]
    notes = []
    if figures.swept_settings(study):
        files.append(figures.save(figures.sensitivity_figure(study, window, scores), out / SENSITIVITY_PNG))
    calibration = study_calibration(study, calibration_episodes, seed) if calibration_episodes > 0 else {}
    if calibration_episodes > 0 and not calibration:
        notes.append("no TP trial has a checkpoint yet: the calibration panel is empty")
    files.append(figures.save(figures.tp_diagnostics_figure(study, calibration), out / DIAGNOSTICS_PNG))
    if len(normalised_scores(scores)[1]) >= MIN_ENVIRONMENTS:
        files.append(figures.save(aggregate_figure(scores, seed=seed), out / AGGREGATE_PNG))
    win_rates = None
    if has_outcomes(study.episodes):
        files.append(figures.save(figures.win_rate_figure(study, window), out / WIN_RATE_PNG))
        win_rates = study_win_rates(study, window, resamples, seed, win_rate_target)
    files += write_summary(table, out, window, resamples, study.problems, win_rates)
    return Report(out, files, table, notes)
