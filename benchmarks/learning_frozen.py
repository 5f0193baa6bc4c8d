"""Each trial's final checkpoint played with its weights held, for `benchmarks/learning.py`'s return report.

A trial's training episodes are played by a policy that moves while it plays. The authors'
published BipedalWalker code logs returns only from a test process that holds the shared weights
for an episode and plays the mean action (docs/results.md, BipedalWalker). This takes that measure
once, at each trial's final checkpoint: `episodes` games per mode, greedy then sampled, on seeds
0, 1, ..., as `rl-tp evaluate --mode greedy sampled` plays them. A report asks for it with
`--frozen-episodes N` (default 0: none played); `study_archive.py pack --frozen-episodes N` stores
it beside an archived trial (`FROZEN_PLAY_FILE`), and a stored one is always read in place of a
checkpoint. Per arm: the mean over seeds of each seed's mean return, with its 95% interval; for a
TP arm, its difference from the baseline and P(improvement), each with its interval.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np

from rl_tp.analysis import stats
from rl_tp.analysis.defaults import GREEDY, SAMPLED
from rl_tp.analysis.study import Study

FROZEN_PLAY_FILE = "frozen_play.json"
"""A trial folder's stored frozen play (`benchmarks/study_archive.py` writes it), read in place of a checkpoint."""
FROZEN_MODES = (GREEDY, SAMPLED)
FROZEN_PLAY_SEED = 1
"""The bootstrap seed of the frozen-play intervals: a stream of their own, so the report's other intervals stay put."""


def frozen_play(checkpoint: Path, episodes: int) -> dict:
    """The checkpoint's `episodes` games per mode with its weights held: per mode the returns, their mean and std,
    and the mean episode length; with the checkpoint's name and the commit of the code that played."""
    from rl_tp.analysis.evaluation import evaluate, statistics
    from rl_tp.analysis.rollout import restore
    from rl_tp.recording.code_record import rl_tp_commit

    modes = {}
    for evaluation in evaluate(restore(checkpoint), modes=FROZEN_MODES, episodes=episodes):
        figures = statistics(evaluation.rollouts)
        modes[evaluation.mode] = {
            "return_mean": figures["return_mean"],
            "return_std": figures["return_std"],
            "length_mean": figures["length_mean"],
            "returns": [round(float(r.episode_return), 3) for r in evaluation.rollouts],
        }
    return {"checkpoint": checkpoint.name, "commit": rl_tp_commit(), "episodes": episodes, "modes": modes}


def stored_or_played(study: Study, trial: str, stored_file: str, play: Callable[[Path], dict] | None) -> dict | None:
    """A figure of the trial's final checkpoint: the one stored in the trial folder as `stored_file` (an archived
    trial has no checkpoint, only what was computed on it before it was packed), else `play(checkpoint)` where
    `play` is given and the trial has a checkpoint, else None. The TP head's calibration uses it too."""
    stored = Path(study.path) / trial / stored_file
    if stored.exists():
        return json.loads(stored.read_text())
    checkpoint = study.trials.loc[study.trials["trial"] == trial, "checkpoint"].iloc[0]
    if play is None or checkpoint is None:
        return None
    return play(Path(checkpoint))


def with_frozen_play(record: dict, study: Study, trial: str, episodes: int) -> dict:
    """`record` with the trial's frozen play: the stored one if the trial has it, else played from its final
    checkpoint when `episodes` > 0 and it has one, else `record` unchanged."""
    play = partial(frozen_play, episodes=episodes) if episodes > 0 else None
    found = stored_or_played(study, trial, FROZEN_PLAY_FILE, play)
    return record if found is None else record | {"frozen_play": found}


def _mode_means(seeds: list[dict], mode: str) -> list[float]:
    return [s["frozen_play"]["modes"][mode]["return_mean"] for s in seeds if "frozen_play" in s]


def frozen_figures(mine: list[dict], baseline: list[dict], rng: np.random.Generator) -> dict:
    """An arm's frozen-play figures per mode (`frozen_<mode>_...`), over the seeds that played; none if none did.

    `_return` is the mean over seeds of each seed's mean return, `_seeds` how many seeds it holds, `_ci_*` its
    95% bootstrap interval (NaN for fewer than 2 seeds). Given the `baseline` arm's seeds (a TP arm; the baseline
    itself passes none), it adds `_difference` (its mean minus the baseline's) and `_p_improvement`, each with its
    interval (arms resampled independently); every interval is drawn from `rng`.
    """
    figures: dict = {}
    for mode in FROZEN_MODES:
        values = _mode_means(mine, mode)
        if not values:
            continue
        key = f"frozen_{mode}"
        low, high = stats.bootstrap_interval(values, rng=rng)
        figures |= {f"{key}_seeds": len(values), f"{key}_return": float(np.mean(values))}
        figures |= {f"{key}_return_ci_low": low, f"{key}_return_ci_high": high}
        control = _mode_means(baseline, mode)
        if not control:
            continue
        for name, statistic in (("difference", stats.mean_difference), ("p_improvement", stats.pairwise_improvement)):
            low, high = stats.two_sample_interval(statistic, values, control, rng=rng)
            figures[f"{key}_{name}"] = float(statistic(np.asarray(values), np.asarray(control)))
            figures |= {f"{key}_{name}_ci_low": low, f"{key}_{name}_ci_high": high}
    return figures


def frozen_text(seed: dict) -> str:
    """`greedy / sampled` mean returns of a seed's frozen play, for the report's per-seed lines; empty without."""
    modes = seed.get("frozen_play", {}).get("modes", {})
    return " / ".join(f"{modes[mode]['return_mean']:.2f}" for mode in FROZEN_MODES if mode in modes)
