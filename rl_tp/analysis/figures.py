"""The paper's kind of figures, as matplotlib `Figure`s (not pyplot-managed, so nothing leaks).

Colours follow one fixed pair everywhere: the baseline (lambda_TP = 0, the
paper's "A3C") in blue and TP (the paper's "A3C-TP") in red; when a setting
has several TP coefficients they get shades of red (the darker, the larger
the coefficient). Legends read `<ALGO>` and `<ALGO>-TP`,
with the coefficient when there are several. Every figure has one panel (or
column) per setting, i.e. per environment in a study that sweeps only that.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

from rl_tp._extras import require

require("analysis")

import matplotlib  # noqa: E402
import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import EngFormatter

from rl_tp.analysis.calibration import Calibration
from rl_tp.analysis.curves import Axis, Curve, group_curve, mean_over_seeds
from rl_tp.analysis.outcomes import games
from rl_tp.analysis.study import Study
from rl_tp.recording.outcomes import LOSS, TIE, WIN

BASELINE_COLOR = "#1f77b4"  # blue: A3C
TP_COLOR = "#d62728"  # red: A3C-TP
BASELINE_LINEWIDTH = 3.2
PANEL_SIZE = (4.8, 3.4)
DPI = 100
MAX_FAINT_POINTS = 3000
"""Per trial, at most this many raw episode returns are drawn (evenly thinned), so huge studies stay plottable."""
AXIS_LABELS = {"env_steps": "env steps", "episode": "episodes"}


def coefficient_label(algorithm: str, coeff: float, tp_coeffs: list[float]) -> str:
    """`A3C` for the baseline, `A3C-TP` for a single TP coefficient, `A3C-TP (λ=0.5)` among several."""
    if coeff == 0:
        return algorithm
    return f"{algorithm}-TP" if len(tp_coeffs) == 1 else f"{algorithm}-TP (λ={coeff:g})"


def coefficient_color(coeff: float, tp_coeffs: list[float]) -> str:
    if coeff == 0:
        return BASELINE_COLOR
    if len(tp_coeffs) == 1:
        return TP_COLOR
    shade = 0.45 + 0.5 * tp_coeffs.index(coeff) / (len(tp_coeffs) - 1)
    return matplotlib.colors.to_hex(colormaps["Reds"](shade))


def _new_figure(rows: int, columns: int) -> Figure:
    figure = Figure(figsize=(PANEL_SIZE[0] * columns, PANEL_SIZE[1] * rows), dpi=DPI, layout="constrained")
    figure.subplots(rows, columns, squeeze=False)
    return figure


def _compact_counts(figure: Figure) -> Figure:
    """Env-step and episode axes read 200k, 1.5M: plain integers overlap on a narrow panel."""
    for ax in figure.axes:
        if ax.get_xlabel() in AXIS_LABELS.values():
            ax.xaxis.set_major_formatter(EngFormatter(sep=""))
    return figure


def _axes(figure: Figure) -> np.ndarray:
    rows, columns = figure.axes[0].get_subplotspec().get_gridspec().get_geometry()
    return np.array(figure.axes).reshape(rows, columns)


def _band(ax: Axes, curve: Curve, color: str, label: str, linewidth: float = 1.8) -> None:
    if not curve.x.size:
        return
    marker = "o" if curve.x.size < 20 else None  # A curve of a few points (early in a run) stays visible.
    ax.plot(
        curve.x,
        curve.y,
        color=color,
        linewidth=linewidth,
        marker=marker,
        markersize=3,
        label=f"{label} (n={curve.seeds})",
    )
    if curve.seeds > 1:
        ax.fill_between(curve.x, curve.y - curve.std, curve.y + curve.std, color=color, alpha=0.25, linewidth=0)


def _faint_episodes(ax: Axes, episodes: pd.DataFrame, axis: Axis, color: str) -> None:
    for _, trial in episodes.groupby("trial"):
        step = max(1, len(trial) // MAX_FAINT_POINTS)
        thinned = trial.sort_values("episode").iloc[::step]
        ax.scatter(thinned[axis], thinned["episode_return"], s=3, color=color, alpha=0.12, linewidths=0)


def _coefficient_groups(
    study: Study, setting: str, episodes: pd.DataFrame
) -> Iterator[tuple[pd.DataFrame, str, str, float]]:
    """Per TP coefficient of `episodes` (one setting's): its episodes, colour, legend label and line width.

    The baseline is drawn wider, underneath: with one seed, TP and baseline play identical
    episodes until TP's targets become valid, and both lines must stay visible.
    """
    coeffs = sorted(episodes["tp_coeff"].unique())
    tp_coeffs = [c for c in coeffs if c != 0]
    algorithm = study.trials.loc[study.trials["setting"] == setting, "algorithm"].iloc[0]
    for coeff in coeffs:
        width = BASELINE_LINEWIDTH if coeff == 0 else 1.6
        yield (
            episodes[episodes["tp_coeff"] == coeff],
            coefficient_color(coeff, tp_coeffs),
            coefficient_label(algorithm, coeff, tp_coeffs),
            width,
        )


def _setting_panel(ax: Axes, study: Study, setting: str, window: int, axis: Axis, dots: bool = True) -> None:
    episodes = study.episodes[study.episodes["setting"] == setting]
    for group, color, label, width in _coefficient_groups(study, setting, episodes):
        if dots:
            _faint_episodes(ax, group, axis, color)
        _band(ax, group_curve(group, window, axis), color, label, width)
    ax.set_title(setting, fontsize=9)
    ax.set_xlabel(AXIS_LABELS[axis])
    ax.set_ylabel(f"return ({window}-episode moving average)")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="best")


def _settings_with_episodes(study: Study) -> list[str]:
    return sorted(study.episodes["setting"].unique())


Panel = Callable[[Axes, Study, str, int, Axis], None]


def _settings_by_axis_figure(study: Study, settings: list[str], window: int, panel: Panel, title: str) -> Figure:
    """One column per setting: `panel` against env steps (top row) and against episodes (bottom row)."""
    figure = _new_figure(2, max(1, len(settings)))
    axes = _axes(figure)
    for column, setting in enumerate(settings):
        for row, axis in enumerate(("env_steps", "episode")):
            panel(axes[row, column], study, setting, window, axis)
    figure.suptitle(title, fontsize=9)
    return _compact_counts(figure)


def learning_curves_figure(study: Study, window: int) -> Figure:
    """Top row against env steps, bottom row against episodes; mean +- std over seeds, raw episodes faint."""
    return _settings_by_axis_figure(
        study,
        _settings_with_episodes(study),
        window,
        _setting_panel,
        "Learning curves\nband: mean ± std over seeds; dots: single episodes",
    )


def settings_side_by_side_figure(study: Study, window: int, titles: dict[str, str] | None = None) -> Figure:
    """One panel per setting in a row (the paper's per-game figure): the learning curves against env steps.

    Each TP coefficient's line and band are the mean +- std over seeds of the seeds' moving averages, as
    in `learning_curves_figure` (without the single episodes); `titles` names the panels (default: the setting).
    """
    settings = _settings_with_episodes(study)
    figure = _new_figure(1, max(1, len(settings)))
    for ax, setting in zip(_axes(figure)[0], settings, strict=False):
        _setting_panel(ax, study, setting, window, "env_steps", dots=False)
        ax.set_title((titles or {}).get(setting, setting), fontsize=9)
    figure.suptitle(f"Learning curves per setting\nline and band: mean ± std over seeds of the {window}-episode "
                    "moving average of return", fontsize=9)  # fmt: skip
    return _compact_counts(figure)


def swept_settings(study: Study) -> list[str]:
    """Settings with two or more TP coefficients besides the baseline (a lambda_TP sweep)."""
    counts = study.trials[study.trials["tp_coeff"] != 0].groupby("setting")["tp_coeff"].nunique()
    return sorted(s for s in counts[counts >= 2].index if s in set(study.episodes["setting"]))


def sensitivity_figure(study: Study, window: int, final_returns: pd.DataFrame) -> Figure:
    """Per swept setting: one learning curve per coefficient, and final return against lambda_TP.

    `final_returns` is `summary.trial_scores(...)` (one row per trial with `final_return`).
    """
    settings = swept_settings(study)
    figure = _new_figure(max(1, len(settings)), 2)
    axes = _axes(figure)
    for row, setting in enumerate(settings):
        episodes = study.episodes[study.episodes["setting"] == setting]
        coeffs = sorted(episodes["tp_coeff"].unique())
        tp_coeffs = [c for c in coeffs if c != 0]
        colors = {c: coefficient_color(c, tp_coeffs) for c in coeffs}
        for coeff in coeffs:
            _band(
                axes[row, 0],
                group_curve(episodes[episodes["tp_coeff"] == coeff], window, "env_steps"),
                colors[coeff],
                f"λ_TP={coeff:g}",
            )
        axes[row, 0].set(title=setting, xlabel="env steps", ylabel=f"return ({window}-episode moving average)")
        axes[row, 0].title.set_fontsize(9)
        axes[row, 0].legend(fontsize=8)
        scores = final_returns[final_returns["setting"] == setting]
        per_coeff = scores.groupby("tp_coeff")["final_return"].agg(["mean", "std"]).reset_index()
        axes[row, 1].errorbar(
            per_coeff["tp_coeff"],
            per_coeff["mean"],
            yerr=per_coeff["std"].fillna(0),
            color="black",
            marker="o",
            capsize=3,
            label="mean ± std",
        )
        axes[row, 1].scatter(
            scores["tp_coeff"],
            scores["final_return"],
            color=[colors[c] for c in scores["tp_coeff"]],
            s=18,
            zorder=3,
            label="seeds",
        )
        axes[row, 1].set(title="final return (last 10% of episodes)", xlabel="λ_TP", ylabel="return")
        axes[row, 1].title.set_fontsize(9)
        axes[row, 1].legend(fontsize=8)
        for ax in axes[row]:
            ax.grid(alpha=0.3)
    figure.suptitle("λ_TP sensitivity", fontsize=10)
    return _compact_counts(figure)


OUTCOME_LINESTYLES = {LOSS: "--", TIE: ":"}
"""The win rate is each coefficient's band; its loss and tie rates are thinner lines in the same colour."""


def _win_rate_panel(ax: Axes, study: Study, setting: str, window: int, axis: Axis) -> None:
    played = games(study.episodes[study.episodes["setting"] == setting])
    for group, color, label, width in _coefficient_groups(study, setting, played):
        _band(ax, group_curve(group, window, axis, WIN), color, label, width)
        for outcome, style in OUTCOME_LINESTYLES.items():
            curve = group_curve(group, window, axis, outcome)
            ax.plot(curve.x, curve.y, color=color, linestyle=style, linewidth=1.0)
    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Line2D([], [], color="grey", linestyle=style, linewidth=1.0, label=f"{outcome} rate")
        for outcome, style in OUTCOME_LINESTYLES.items()
    ]
    ax.legend(handles=handles, fontsize=8, loc="best")
    ax.set(
        title=setting,
        xlabel=AXIS_LABELS[axis],
        ylabel=f"share of games ({window}-game moving average)",
        ylim=(-0.02, 1.02),
    )
    ax.title.set_fontsize(9)
    ax.grid(alpha=0.3)


def win_rate_figure(study: Study, window: int) -> Figure:
    """Per setting whose episodes have outcomes: win rate against env steps (top) and games played (bottom).

    One band (mean +- std over seeds) per TP coefficient for the win rate, its
    loss (dashed) and tie (dotted) rates as lines in the same colour.
    """
    settings = sorted(games(study.episodes)["setting"].unique())
    return _settings_by_axis_figure(
        study,
        settings,
        window,
        _win_rate_panel,
        "Win rate\nband: win rate, mean ± std over seeds; dashed: loss rate; dotted: tie rate",
    )


def _metric_curves(iterations: pd.DataFrame, metric: str) -> Curve:
    curves = []
    for _, trial in iterations.groupby("trial"):
        trial = trial.dropna(subset=[metric, "env_steps"])
        x, y = trial["env_steps"].to_numpy(dtype=float), trial[metric].to_numpy(dtype=float)
        curves.append(Curve(x, y, np.zeros_like(y), 1))
    return mean_over_seeds(curves, "env_steps")


def calibration_label(algorithm: str, coeff: float, tp_coeffs: list[float], calibration: Calibration) -> str:
    """`A3C-TP: 3 seeds, 15 episodes`: the coefficient's legend label and what its pooled calibration holds."""
    seeds = f"{calibration.seeds} seed{'s' if calibration.seeds != 1 else ''}"
    episodes = f"{calibration.episodes} episode{'s' if calibration.episodes != 1 else ''}"
    return f"{coefficient_label(algorithm, coeff, tp_coeffs)}: {seeds}, {episodes}"


def _calibration_panel(
    ax: Axes, calibrations: dict[float, Calibration], algorithm: str, tp_coeffs: list[float]
) -> None:
    """One line per TP coefficient: its seeds' final checkpoints pooled, with how many seeds and episodes."""
    ax.plot([0, 1], [0, 1], color="grey", linestyle="--", linewidth=1, label="perfect")
    shown_any = False
    for coeff, calibration in sorted(calibrations.items()):
        shown = calibration.counts > 0
        if not shown.any():
            continue
        ax.errorbar(
            calibration.fraction[shown],
            calibration.predicted[shown],
            yerr=calibration.std[shown],
            color=coefficient_color(coeff, tp_coeffs),
            marker="o",
            capsize=3,
            label=calibration_label(algorithm, coeff, tp_coeffs, calibration),
        )
        shown_any = True
    if not shown_any:
        ax.text(0.5, 0.5, "no checkpoint rolled out", ha="center", va="center", transform=ax.transAxes, fontsize=8)
    ax.set(
        xlim=(0, 1),
        ylim=(0, 1.05),
        xlabel="true fraction of the episode elapsed",
        ylabel="predicted closeness to the end",
        title="calibration: final checkpoints, seeds pooled",
    )
    ax.title.set_fontsize(9)
    ax.legend(fontsize=8)


def tp_diagnostics_figure(study: Study, calibration: dict[str, dict[float, Calibration]] | None = None) -> Figure:
    """Per setting: TP loss and prediction/target correlation over training, and the calibration plot.

    `calibration` is `report.study_calibration(...)`: per setting, per TP coefficient.
    """
    settings = sorted(study.trials["setting"].unique())
    figure = _new_figure(max(1, len(settings)), 3)
    axes = _axes(figure)
    for row, setting in enumerate(settings):
        iterations = study.iterations[(study.iterations["setting"] == setting) & (study.iterations["tp_coeff"] != 0)]
        trials = study.trials[study.trials["setting"] == setting]
        algorithm = trials["algorithm"].iloc[0]
        # From the trials, not the iterations: a coefficient whose trials report nothing yet keeps its colour.
        tp_coeffs = sorted(trials.loc[trials["tp_coeff"] != 0, "tp_coeff"].unique())
        for column, (metric, label) in enumerate(
            (("tp_loss", "TP loss (MSE)"), ("tp_prediction_target_corr", "corr(prediction, target)"))
        ):
            ax = axes[row, column]
            for coeff in tp_coeffs:
                group = iterations[iterations["tp_coeff"] == coeff]
                if metric in group and group[metric].notna().any():
                    _band(
                        ax,
                        _metric_curves(group, metric),
                        coefficient_color(coeff, tp_coeffs),
                        coefficient_label(algorithm, coeff, tp_coeffs),
                    )
            ax.set(xlabel="env steps", ylabel=label, title=f"{setting}: {label}")
            ax.title.set_fontsize(9)
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8)
            else:
                ax.text(
                    0.5, 0.5, "no TP metric logged yet", ha="center", va="center", transform=ax.transAxes, fontsize=8
                )
        _calibration_panel(axes[row, 2], (calibration or {}).get(setting, {}), algorithm, tp_coeffs)
    figure.suptitle("Terminal Prediction diagnostics (TP trials, mean ± std over seeds)", fontsize=10)
    return _compact_counts(figure)


def save(figure: Figure, path: Path) -> Path:
    """Write the figure as PNG at its own size (no tight cropping, so the size is predictable)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, format="png", dpi=figure.dpi)
    return path
