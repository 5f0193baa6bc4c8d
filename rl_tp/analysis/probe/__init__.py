"""The predictability probe: can the TP target i/N be read at all, and by what, under a checkpoint's policy?

A TP head that does not follow its target (Freeway, Mini Pommerman) says
nothing by itself about why: the auxiliary gradient may have been too weak,
the trunk may not carry what the head needs, or the target may simply not be
in the observations under this policy. The probe separates these on the
same recorded episodes (`probe.record`), split by episode into fit and
held-out ones, and scores on the held-out ones (`probe.score`):

- (a) `online_head`: the checkpoint's TP head as it is;
- (b) `linear_probe_features`: a ridge regression on the frozen trunk's
  features: does the trunk carry the target (linearly);
  `linear_probe_state`, for a recurrent module, the same on its state;
- (c) `fresh_network`: a re-initialised copy of the same network trained on
  the target alone: is the target readable from the observations (and, for a
  recurrent network, their history) at all;
- (d) `constant`: the fit episodes' mean target, R^2 0 by definition; and
  `clock`, where every episode has the same length T, the clock i/T itself.

The fitted predictors learn the target the run trained its head towards
(`min(1, i/N)`, or `i/N` for a run with `clip=False`); every predictor is
scored against both. N is the run's own (the tracker's, from the checkpoint).

The probe is one package of `rl_tp.analysis`: `record` plays and records a checkpoint's episodes,
`fit` fits the ridge regressions and the fresh network, `score` scores them with bootstrap
intervals over episodes, `figure` draws the result; this module joins them (`probe`).

May import: as `rl_tp.analysis`: `rl_tp`, `rl_tp.tp`, `rl_tp.envs` and `rl_tp.recording`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from rl_tp.analysis.calibration import Calibration, calibrate
from rl_tp.analysis.defaults import FIT_STEPS, HELD_OUT_FRACTION, MIN_EPISODES, PROBE_RESAMPLES
from rl_tp.analysis.probe.fit import NetworkFit, fit_network, fit_ridge, predict_network
from rl_tp.analysis.probe.record import ProbeEpisode
from rl_tp.analysis.probe.score import CONFIDENCE, Score, bootstrap_counts, episode_sums, score
from rl_tp.analysis.progress_bar import ProgressBar
from rl_tp.analysis.rollout import one_torch_thread
from rl_tp.tp.targets import tp_targets

ONLINE, FEATURES, STATE, FRESH, CONSTANT, CLOCK = (
    "online_head",
    "linear_probe_features",
    "linear_probe_state",
    "fresh_network",
    "constant",
    "clock",
)
LABELS = {
    ONLINE: "(a) online TP head",
    FEATURES: "(b) linear probe, trunk features",
    STATE: "(b) linear probe, recurrent state",
    FRESH: "(c) fresh network trained on the target",
    CONSTANT: "(d) best constant (fit mean)",
    CLOCK: "(d) clock i/T (fixed length)",
}
CLIPPED, UNCLIPPED = "clipped", "unclipped"
TARGET = "target"
"""`ProbeResult.calibration`'s entry for the fitted target itself (its binned mean: i/N is not i/T)."""


@dataclass(frozen=True)
class ProbeResult:
    """Every predictor's held-out predictions and scores, and how they were obtained.

    `scores[predictor][target][metric]`, target `clipped` or `unclipped`,
    metric `mse`, `r2`, `pearson`. `calibration[name]`: the binned mean of a
    predictor (or of the `target`) against the fraction of the episode elapsed.
    """

    mean_length: float
    fit_target: str
    fit_episodes: list[int]
    held_out: list[int]
    fixed_length: int | None
    scores: dict[str, dict[str, dict[str, Score]]]
    ridge_alphas: dict[str, float]
    network_fit: NetworkFit
    calibration: dict[str, Calibration]
    resamples: int

    def to_json(self) -> dict[str, Any]:
        return {
            "episode_length_mean": self.mean_length,
            "fit_target": self.fit_target,
            "episodes": {"fit": self.fit_episodes, "held_out": self.held_out, "fixed_length": self.fixed_length},
            "bootstrap": {"unit": "held-out episode", "resamples": self.resamples, "confidence": CONFIDENCE},
            "ridge_alpha": self.ridge_alphas,
            "fresh_network_fit": dataclasses.asdict(self.network_fit),
            "scores": {
                name: {
                    "label": LABELS[name],
                    **{
                        target: {metric: s.to_json() for metric, s in metrics.items()}
                        for target, metrics in targets.items()
                    },
                }
                for name, targets in self.scores.items()
            },
            "calibration": {
                "fraction": self.calibration[TARGET].fraction.tolist(),
                "steps": self.calibration[TARGET].counts.tolist(),
                **{name: _nan_to_none(c.predicted) for name, c in self.calibration.items()},
            },
        }


def _nan_to_none(values: np.ndarray) -> list[float | None]:
    return [None if np.isnan(v) else float(v) for v in values]


def split_episodes(count: int, held_out_fraction: float, seed: int) -> tuple[list[int], list[int]]:
    """Episode indices to fit on and to hold out, drawn at random (`seed`); two of each at least."""
    held = min(count - 2, max(2, round(held_out_fraction * count)))
    order = np.random.default_rng([seed, 1]).permutation(count)
    return sorted(int(i) for i in order[held:]), sorted(int(i) for i in order[:held])


def _fresh_network(
    make_network: Callable[[], torch.nn.Module],
    fit: Sequence[ProbeEpisode],
    targets: Sequence[np.ndarray],
    held: Sequence[ProbeEpisode],
    *,
    sequential: bool,
    fit_steps: int,
    seed: int,
) -> tuple[list[np.ndarray], NetworkFit]:
    """(c): a fresh network fitted on the fit episodes, and its predictions on the held-out ones.

    On one torch thread: on two busy cores a step of a small MLP took 5 ms
    on one and 65 ms on two (the thread pool's spinning).
    """
    network = make_network()
    with one_torch_thread(), ProgressBar("fitting a fresh network", fit_steps) as bar:
        report = fit_network(
            network,
            [e.observations for e in fit],
            targets,
            sequential=sequential,
            max_steps=fit_steps,
            seed=seed,
            on_step=lambda step, loss: bar.update(step, f"loss {loss:.5f}"),
        )
        bar.note = f"loss {report.loss:.5f}, stopped: {report.stopped}"
        return predict_network(network, [e.observations for e in held], sequential=sequential), report


def probe(
    episodes: Sequence[ProbeEpisode],
    mean_length: float,
    make_network: Callable[[], torch.nn.Module],
    *,
    sequential: bool,
    clip: bool = True,
    held_out_fraction: float = HELD_OUT_FRACTION,
    fit_steps: int = FIT_STEPS,
    resamples: int = PROBE_RESAMPLES,
    seed: int = 0,
) -> ProbeResult:
    """Fit (b) and (c) on the fit episodes, score (a)-(d) on the held-out ones, against targets i/N.

    `make_network()` is a fresh, untrained network for (c) (observations
    `[B, T, *obs]` -> predictions `[B, T]`; `probe.fit.ModuleTPOutput` for an
    RLModule); `sequential`: it is recurrent and is trained on whole episodes.
    `clip`: the run clipped its targets at 1, so (b) and (c) learn those.
    """
    if len(episodes) < MIN_EPISODES:
        raise ValueError(f"the probe needs {MIN_EPISODES} episodes at least, got {len(episodes)}")
    fit_index, held_index = split_episodes(len(episodes), held_out_fraction, seed)
    fit, held = [episodes[i] for i in fit_index], [episodes[i] for i in held_index]
    fit_target = CLIPPED if clip else UNCLIPPED

    def targets(kind: str, among: Sequence[ProbeEpisode]) -> list[np.ndarray]:
        return [tp_targets(np.arange(e.length), mean_length, clip=kind == CLIPPED)[0] for e in among]

    predictions: dict[str, list[np.ndarray]] = {ONLINE: [e.predictions for e in held]}
    alphas = {}
    for name, inputs in ((FEATURES, "features"), (STATE, "states")):
        if any(getattr(e, inputs) is None for e in episodes):
            continue
        ridge = fit_ridge([getattr(e, inputs) for e in fit], targets(fit_target, fit))
        predictions[name], alphas[name] = [ridge.predict(getattr(e, inputs)) for e in held], ridge.alpha
    predictions[FRESH], network_fit = _fresh_network(
        make_network, fit, targets(fit_target, fit), held, sequential=sequential, fit_steps=fit_steps, seed=seed
    )
    lengths = {e.length for e in episodes}
    fixed_length = lengths.pop() if len(lengths) == 1 else None
    if fixed_length is not None:
        predictions[CLOCK] = [np.arange(e.length) / fixed_length for e in held]

    counts = bootstrap_counts(len(held), resamples, np.random.default_rng([seed, 2]))
    scores: dict[str, dict[str, dict[str, Score]]] = {name: {} for name in [*predictions, CONSTANT]}
    curves = dict(predictions)
    for kind in (CLIPPED, UNCLIPPED):
        constant = float(np.concatenate(targets(kind, fit)).astype(np.float64).mean())
        held_targets = targets(kind, held)
        constants = [np.full(len(t), constant) for t in held_targets]
        for name, predicted in {**predictions, CONSTANT: constants}.items():
            scores[name][kind] = score(episode_sums(predicted, held_targets, constant), counts)
        if kind == fit_target:
            curves.update({CONSTANT: constants, TARGET: held_targets})
    calibration = {
        name: calibrate([dataclasses.replace(e.rollout, tp_predictions=p) for e, p in zip(held, values, strict=True)])
        for name, values in curves.items()
    }
    return ProbeResult(
        mean_length,
        fit_target,
        fit_index,
        held_index,
        fixed_length,
        scores,
        alphas,
        network_fit,
        calibration,
        resamples,
    )
