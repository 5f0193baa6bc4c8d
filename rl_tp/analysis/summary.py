"""The summary table: per setting and TP coefficient, three scores over seeds, and TP vs baseline.

Scores per trial: final performance (mean return over the last 10% of its
episodes), area under the learning curve (the moving average against env
steps, divided by the step span: the mean height of the curve) and env steps
until the moving average first reaches a threshold (the one asked for, else
the study file's `report.threshold`, else per setting the baseline's mean
final performance: "how soon does it get where the baseline ends up"). Each
is reported as mean +- std over seeds with a 95% bootstrap interval; each TP
coefficient is compared with the setting's baseline (coefficient 0) by the
difference of means, its bootstrap interval and a Welch t-test p-value, and
by the ratio of the two arms' standard deviations of final return over seeds
with its bootstrap interval (the paper's "lower variance"). The
`verdict` column says in words what may be concluded, and says plainly when
the seeds are too few for anything.
A study whose episodes record who won (Mini Pommerman) also gets the win-rate
table of `outcomes` (its columns in `summary.csv`, a section in `summary.md`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from rl_tp.analysis import outcomes, stats
from rl_tp.analysis.curves import smoothed
from rl_tp.analysis.study import GROUP_KEYS, Study

METRICS = {
    "final_return": "final return",
    "auc": "AUC",
    "steps_to_threshold": "steps to threshold",
}
ALPHA = 0.05
SPREAD_STREAM = 1
"""Mixed into `summarize`'s seed for the spread ratio's bootstrap, so adding it moved none of the other intervals."""
SUMMARY_CSV = "summary.csv"
SUMMARY_MD = "summary.md"


SCORE_COLUMNS = ["trial", *GROUP_KEYS, "seed", "episodes", "final_return", "auc", "threshold", "steps_to_threshold"]
"""The columns of `trial_scores`' frame (one row per trial that has an episode)."""


def trial_scores(study: Study, window: int, threshold: float | None = None) -> pd.DataFrame:
    """One row per trial that has episodes: its final return, AUC and steps to the threshold.

    `threshold` None: the study file's `report.threshold` (`Study.reporting`), else per setting the
    baseline's mean final return; every tool scores through here, so all of them define it alike.
    With no trial that has an episode (a study that is still starting, or whose finished trials
    are not in yet) the frame is empty but has its columns, so `scores.empty` says so and the
    tables made from it do not fail on a missing column; `summarize` refuses it in one line.
    """
    if threshold is None:
        threshold = study.reporting.threshold
    rows = []
    for _, trial in study.trials.iterrows():
        episodes = study.episodes[study.episodes["trial"] == trial["trial"]]
        if episodes.empty:
            continue
        frame = smoothed(episodes, window)
        by_step = frame.dropna(subset=["env_steps"]).groupby("env_steps").last().reset_index()
        rows.append(
            {
                **{k: trial[k] for k in ["trial", *GROUP_KEYS, "seed"]},
                "episodes": len(frame),
                "final_return": stats.final_performance(frame["episode_return"]),
                "auc": stats.area_under_curve(by_step["env_steps"], by_step["smoothed"]),
                "_frame": frame,
            }
        )
    if not rows:
        return pd.DataFrame(columns=SCORE_COLUMNS)
    scores = pd.DataFrame(rows)
    scores["threshold"] = threshold if threshold is not None else scores["setting"].map(_default_thresholds(scores))
    scores["steps_to_threshold"] = [
        stats.steps_to_threshold(row["_frame"]["env_steps"], row["_frame"]["smoothed"], row["threshold"])
        for _, row in scores.iterrows()
    ]
    return scores.drop(columns="_frame")


def _default_thresholds(scores: pd.DataFrame) -> dict[str, float]:
    """Per setting: the baseline's mean final return (all trials' when it has no baseline)."""
    thresholds = {}
    for setting, group in scores.groupby("setting"):
        baseline = group[group["tp_coeff"] == 0]
        thresholds[setting] = float((baseline if len(baseline) else group)["final_return"].mean())
    return thresholds


def _verdict(coeff: float, seeds: int, baseline_seeds: int, diff: float, low: float, high: float, p: float) -> str:
    if coeff == 0:
        return "baseline"
    if baseline_seeds == 0:
        return "no baseline (tp coeff 0) in this setting to compare with"
    if min(seeds, baseline_seeds) < stats.MIN_SEEDS:
        return (
            f"too few seeds to conclude anything ({seeds} TP vs {baseline_seeds} baseline; "
            f"need at least {stats.MIN_SEEDS} per arm)"
        )
    if np.isfinite(p) and p < ALPHA and (low > 0 or high < 0):
        return f"TP {'better' if diff > 0 else 'worse'} on final return (p={p:.3g})"
    return f"no detectable difference in final return (p={p:.3g})"


def summarize(scores: pd.DataFrame, resamples: int = stats.BOOTSTRAP_RESAMPLES, seed: int = 0) -> pd.DataFrame:
    """Aggregate `trial_scores` into one row per (setting, tp_coeff), with the comparison to the baseline.

    `seed` fixes the bootstrap's random stream, so the same study gives the same table.
    Raises `ValueError` (one line) for scores with no trial: there is nothing to summarise.
    """
    if scores.empty:
        raise ValueError("no trial has reported an episode yet: nothing to summarise")
    rng = np.random.default_rng(seed)
    spread_rng = np.random.default_rng([seed, SPREAD_STREAM])  # Its own stream: the other intervals stay put.
    rows = []
    for keys, group in scores.groupby(GROUP_KEYS, sort=True):
        setting = keys[0]
        baseline = scores[(scores["setting"] == setting) & (scores["tp_coeff"] == 0)]
        row = dict(zip(GROUP_KEYS, keys, strict=True), seeds=len(group), threshold=float(group["threshold"].iloc[0]))
        row["reached_threshold"] = f"{int(group['steps_to_threshold'].notna().sum())}/{len(group)}"
        is_tp = keys[3] != 0 and len(baseline) > 0
        for metric in METRICS:
            control = baseline[metric].to_numpy(dtype=float) if is_tp else None
            estimates = stats.estimates(group[metric].to_numpy(dtype=float), control, resamples, rng)
            row.update({f"{metric}_{name}": value for name, value in estimates.items()})
        control = baseline["final_return"].to_numpy(dtype=float) if is_tp else None
        row.update(_spread_ratio(group["final_return"].to_numpy(dtype=float), control, resamples, spread_rng))
        row["verdict"] = _verdict(
            keys[3],
            len(group),
            len(baseline),
            row["final_return_diff"],
            row["final_return_diff_ci_low"],
            row["final_return_diff_ci_high"],
            row["final_return_p_value"],
        )
        rows.append(row)
    return pd.DataFrame(rows)


def _spread_ratio(
    values: np.ndarray, control: np.ndarray | None, resamples: int, rng: np.random.Generator
) -> dict[str, float]:
    """`final_return_std_ratio`: a TP arm's std of final return over seeds divided by the baseline's, with its
    percentile-bootstrap interval (arms resampled independently); NaN without a control or 2 seeds an arm."""
    keys = ("final_return_std_ratio", "final_return_std_ratio_ci_low", "final_return_std_ratio_ci_high")
    if control is None:
        return dict.fromkeys(keys, float("nan"))
    low, high = stats.std_ratio_interval(values, control, resamples, rng=rng)
    return dict(zip(keys, (stats.std_ratio(values, control), low, high), strict=True))


def _number(value: float) -> str:
    if not np.isfinite(value):
        return "–"
    return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.3g}"


def _estimate(row: pd.Series, metric: str) -> str:
    text = f"{_number(row[f'{metric}_mean'])} ± {_number(row[f'{metric}_std'])}"
    return text + f" [{_number(row[f'{metric}_ci_low'])}, {_number(row[f'{metric}_ci_high'])}]"


def _difference(row: pd.Series, metric: str) -> str:
    if not np.isfinite(row[f"{metric}_diff"]):
        return "–"
    text = (
        f"{_number(row[f'{metric}_diff'])} "
        f"[{_number(row[f'{metric}_diff_ci_low'])}, {_number(row[f'{metric}_diff_ci_high'])}]"
    )
    return text + f", p={_number(row[f'{metric}_p_value'])}"


def _markdown_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(cell.replace("|", "\\|") for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def _with_interval(row: pd.Series, column: str) -> str:
    """`value [ci_low, ci_high]` of `column` and its `_ci_low` / `_ci_high` columns, or "–" where it is undefined."""
    if not np.isfinite(row[column]):
        return "–"
    return f"{_number(row[column])} [{_number(row[f'{column}_ci_low'])}, {_number(row[f'{column}_ci_high'])}]"


def _spread(row: pd.Series) -> str:
    return _with_interval(row, "final_return_std_ratio")


def _improvement(row: pd.Series, metric: str) -> str:
    return _with_interval(row, f"{metric}_p_improvement")


def win_rate_markdown(win_rates: pd.DataFrame, window: int) -> list[str]:
    """The `## Win rate` section of `summary.md` (`outcomes.summarize_outcomes`'s table), as lines."""
    thresholds = outcomes.scored_thresholds(win_rates)
    header = ["setting", "λ_TP", "seeds", "games", "final win rate", "final win / loss / tie", "win-rate AUC"]
    header += [f"steps to {outcomes.percent(t)}% wins" for t in thresholds]
    header += ["Δ final win rate vs baseline", "P(TP > baseline): final win rate", "P(TP > baseline): AUC"]
    rows = []
    for _, row in win_rates.iterrows():
        split = " / ".join(_number(row[f"final_{outcome}_rate_mean"]) for outcome in outcomes.OUTCOMES)
        steps = [
            _estimate(row, outcomes.steps_column(t)) + f" (reached {row[outcomes.reached_column(t)]})"
            for t in thresholds
        ]
        rows.append(
            [
                row["setting"],
                f"{row['tp_coeff']:g}",
                str(row["win_rate_seeds"]),
                f"{int(row['games']):,}",
                _estimate(row, "final_win_rate"),
                split,
                _estimate(row, "win_rate_auc"),
                *steps,
                _difference(row, "final_win_rate"),
                _improvement(row, "final_win_rate"),
                _improvement(row, "win_rate_auc"),
            ]
        )
    targets = ", ".join(f"{outcomes.percent(t)}%" for t in thresholds)
    return [
        "## Win rate",
        "",
        "Games: the episodes whose environment says who won (Mini Pommerman: a win when the learner is among the final "
        "step's `winners`, a loss when the opponent is, a tie when neither is: both died on the same step, or the "
        "800-step limit). "
        f"Win rate: the share of wins over the last {window} games (of all games so far, until {window} are played). "
        "Final: the share of wins / losses / ties over each trial's last 10% of games. "
        "AUC: the win rate against env steps, divided by the step span. "
        f"Steps to {targets}: env steps until the win rate over a full window of {window} games first reaches it "
        "(mean over the seeds that reached it). "
        "P(TP > baseline): the probability that a TP seed scores higher than a baseline seed, ties counted half "
        "(0.5: no difference) [bootstrap interval, arms resampled independently].",
        "",
        _markdown_table(header, rows),
    ]


def summary_markdown(
    table: pd.DataFrame, window: int, resamples: int, problems: list[str], win_rates: pd.DataFrame | None = None
) -> str:
    """`summary.md`: the table with estimates as `mean ± std [95% CI]`, the verdicts and the caveats.

    With a non-empty `win_rates` (`outcomes.summarize_outcomes`) a `## Win rate` section follows the table.
    """
    header = ["setting", "λ_TP", "seeds"] + [f"{label}" for label in METRICS.values()]
    header += [f"Δ {label} vs baseline" for label in METRICS.values()]
    header += ["std of final return, TP / baseline", "verdict"]
    rows = []
    for _, row in table.iterrows():
        steps = (
            _estimate(row, "steps_to_threshold")
            + f" (reached {row['reached_threshold']}, threshold {_number(row['threshold'])})"
        )
        rows.append(
            [
                row["setting"],
                f"{row['tp_coeff']:g}",
                str(row["seeds"]),
                _estimate(row, "final_return"),
                _estimate(row, "auc"),
                steps,
            ]
            + [_difference(row, metric) for metric in METRICS]
            + [_spread(row), row["verdict"]]
        )
    few = table[table["verdict"].str.startswith("too few seeds")]
    lines = ["# Study summary", ""]
    if len(few):
        lines += [
            f"**Too few seeds to conclude anything** for {len(few)} of {len(table[table['tp_coeff'] != 0])} TP rows: "
            f"with fewer than {stats.MIN_SEEDS} seeds per arm the intervals and p-values below "
            "are not evidence either way.",
            "",
        ]
    lines += [
        "Estimates are mean ± std over seeds "
        f"[95% percentile-bootstrap interval of the mean, {resamples:,} resamples]. "
        "Final return: mean return of each trial's last 10% of episodes. "
        f"AUC: the {window}-episode moving average of return against env steps, divided by the step span. "
        "Steps to threshold: env steps until that moving average first reaches the threshold "
        "(mean over the seeds that reached it). "
        "Δ: TP mean minus baseline (λ_TP = 0) mean [bootstrap interval, arms resampled independently], "
        "p: two-sided Welch t-test. "
        "std of final return, TP / baseline: how widely the TP seeds' final returns spread against the "
        "baseline's (below 1: less) [bootstrap interval, arms resampled independently].",
        "",
        _markdown_table(header, rows),
    ]
    if win_rates is not None and len(win_rates):
        lines += [""] + win_rate_markdown(win_rates, window)
    if problems:
        lines += ["", "## Not read (a running study has some)", ""] + [f"- {p}" for p in problems]
    return "\n".join(lines) + "\n"


def write_summary(
    table: pd.DataFrame,
    out: Path,
    window: int,
    resamples: int,
    problems: list[str],
    win_rates: pd.DataFrame | None = None,
) -> list[Path]:
    """Write `summary.csv` (every number) and `summary.md` (readable); return their paths.

    A non-empty `win_rates` adds its columns to the rows of `summary.csv` (same
    setting and coefficient) and its section to `summary.md`.
    """
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = out / SUMMARY_CSV, out / SUMMARY_MD
    with_win_rates = win_rates is not None and len(win_rates)
    (table.merge(win_rates, on=GROUP_KEYS, how="left") if with_win_rates else table).to_csv(csv_path, index=False)
    md_path.write_text(summary_markdown(table, window, resamples, problems, win_rates))
    return [csv_path, md_path]


FINAL_RETURN_DEFINITION = "final return: mean return of each trial's last 10% of episodes"
CONSOLE_HEADER = f"Summary ({FINAL_RETURN_DEFINITION}; mean ± std over seeds [95% bootstrap interval]):"


def console_table(table: pd.DataFrame) -> str:
    """The summary as the runner prints it at the end: final return with its interval, Δ vs baseline, verdict."""
    rows = [
        {
            "setting": row["setting"],
            "λ_TP": f"{row['tp_coeff']:g}",
            "seeds": str(row["seeds"]),
            "final return": _estimate(row, "final_return"),
            "Δ vs baseline": _difference(row, "final_return"),
            "verdict": row["verdict"],
        }
        for _, row in table.iterrows()
    ]
    frame = pd.DataFrame(rows)
    widths = {c: max(len(c), *(len(v) for v in frame[c])) for c in frame.columns}
    lines = ["  ".join(c.ljust(widths[c]) for c in frame.columns).rstrip()]
    lines += ["  ".join(str(r[c]).ljust(widths[c]) for c in frame.columns).rstrip() for _, r in frame.iterrows()]
    few = table[table["verdict"].str.startswith("too few seeds")]
    if len(few):
        lines.append(
            f"Too few seeds to conclude anything: with fewer than {stats.MIN_SEEDS} seeds per arm "
            "the intervals and p-values are not evidence either way."
        )
    return "\n".join(lines)


def write_study_summary(
    study: Study,
    out: Path,
    window: int,
    resamples: int = stats.BOOTSTRAP_RESAMPLES,
    seed: int = 0,
    threshold: float | None = None,
) -> pd.DataFrame:
    """Score, summarise and write `summary.csv` / `summary.md` of a study into `out`; return the table.

    The one place a study's summary is made: the runner calls it when a run
    ends (into `STUDY/analysis/`), `rl-tp analyze` through `write_report`.
    """
    table = summarize(trial_scores(study, window, threshold), resamples, seed)
    write_summary(
        table, out, window, resamples, study.problems, outcomes.study_win_rates(study, window, resamples, seed)
    )
    return table
