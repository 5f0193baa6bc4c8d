"""The probe's figure: each predictor's binned mean against the fraction of the episode elapsed, held-out episodes.

One panel, so the online head (a), the linear probes (b) and the fresh
network (c) read against each other and against the target they were scored
on (its binned mean, dashed: i/N is the diagonal only where episodes last
about N steps). The legend gives each one's held-out R^2.
"""

from __future__ import annotations

from pathlib import Path

from rl_tp._extras import require
from rl_tp.analysis.errors import AnalysisError
from rl_tp.analysis.probe import CONSTANT, FEATURES, FRESH, LABELS, ONLINE, STATE, TARGET, ProbeResult

DRAWN = (ONLINE, FEATURES, STATE, FRESH, CONSTANT)
COLOURS = {ONLINE: "tab:red", FEATURES: "tab:blue", STATE: "tab:purple", FRESH: "tab:green", CONSTANT: "tab:gray"}


def write_probe_figure(result: ProbeResult, path: Path, title: str) -> Path:
    """Write the figure as a PNG to `path`."""
    require("analysis")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(6.4, 4.8))
    target = result.calibration[TARGET]
    axes.plot([0, 1], [0, 1], ":", color="black", linewidth=0.8, label="fraction elapsed i/T")
    axes.plot(target.fraction, target.predicted, "--", color="black", label=f"target ({result.fit_target} i/N)")
    for name in DRAWN:
        if name not in result.calibration:
            continue
        r2 = result.scores[name][result.fit_target]["r2"].value
        curve = result.calibration[name]
        axes.plot(curve.fraction, curve.predicted, "o-", color=COLOURS[name], label=f"{LABELS[name]}: R² {r2:.2f}")
    axes.set_xlabel("fraction of the episode elapsed, i / T")
    axes.set_ylabel("prediction (binned mean over held-out steps)")
    axes.set_xlim(0, 1)
    axes.set_title(title, fontsize=9)
    axes.legend(fontsize=7, loc="upper left")
    figure.tight_layout()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        figure.savefig(path, dpi=120)
    except OSError as error:
        raise AnalysisError(path, f"cannot be written ({error.strerror or error})") from None
    finally:
        plt.close(figure)
    return path
