"""The TP loss and its diagnostics, shared by every learner (and A3C's workers).

`L_TP` is the mean squared error between the TP head's prediction and the
target over the batch's valid steps (TP mask times the algorithm's loss mask).

The diagnostics cost nothing on the loss path: `TPStatistics.observe` only
keeps references to the last minibatch's detached tensors, `end_update`
reduces them once per update (PPO's many minibatch steps, or one A3C rollout,
make one update), and `summarise` turns the latest update into the logged
figures only when they are logged. The prediction-target correlation over one
short batch says little (a 20-step A3C rollout covers a sliver of an episode), so it is
taken over the valid steps of the last `window` updates.
"""

from __future__ import annotations

import collections

import numpy as np
import torch

DEFAULT_CORRELATION_WINDOW = 50
"""Updates whose valid steps the logged `tp_prediction_target_corr` pools."""


def tp_loss(predictions: torch.Tensor, targets: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """The masked MSE; with no valid step an exact zero that still depends on the head (so the graph is well-formed)."""
    mask = mask.to(predictions.dtype)
    squared_errors = torch.square(predictions - targets.to(predictions.dtype)) * mask
    return squared_errors.sum() / torch.clamp(mask.sum(), min=1.0)


_CONSTANT = 1e-12
"""Relative size of a sum of squares below which a side counts as constant (rounding, not variation)."""


def _pooled_pearson(sums: np.ndarray) -> float | None:
    """Pearson correlation from pooled sums `[n, Sx, Sy, Sxx, Syy, Sxy]`; None unless both sides vary."""
    n, sx, sy, sxx, syy, sxy = sums
    if n < 2:
        return None
    var_x, var_y = sxx - sx * sx / n, syy - sy * sy / n
    # Rounding leaves ~1e-16 of Sxx where a side is constant: treat that as no variation.
    if var_x <= _CONSTANT * sxx or var_y <= _CONSTANT * syy:
        return None
    return float(np.clip((sxy - sx * sy / n) / np.sqrt(var_x * var_y), -1.0, 1.0))


class TPStatistics:
    """One module's TP diagnostics: the last batch of each update, the correlation over a window of updates.

    Three calls, each as often as it must be: `observe` on every minibatch (keeps references),
    `end_update` once per update (a handful of reductions into the window), and `summarise`
    when the diagnostics are logged (the stats of the latest update). A learner whose metrics
    are reduced after every update summarises every update; an A3C worker, which reports its
    metrics every `metrics_report_interval_s`, summarises only then, and skips the work for the
    updates in between, whose window-1 values would be overwritten unread.

    The window keeps each update's sums (steps, sum of predictions, of targets, of their squares and
    of their product) rather than its steps, so the pooled correlation costs a handful of
    reductions per update whatever the batch size, and a sum over the window's six-number rows.
    """

    def __init__(self, window: int = DEFAULT_CORRELATION_WINDOW) -> None:
        self._last: tuple[torch.Tensor, ...] | None = None
        self._latest: tuple[torch.Tensor, int, int, float, float] | None = None  # loss, n, steps, Sp, St
        self._window = collections.deque(maxlen=window)  # [n, Sp, St, Spp, Stt, Spt] of each update's valid steps

    def observe(self, predictions: torch.Tensor, targets: torch.Tensor, mask: torch.Tensor, loss: torch.Tensor) -> None:
        """Remember this minibatch (no computation: the update's last one is summarised)."""
        self._last = (predictions.detach(), targets.detach(), mask.detach(), loss.detach())

    def end_update(self) -> None:
        """Close the update just finished: its last minibatch's sums go into the window (no-op if TP saw none)."""
        if self._last is None:
            return
        predictions, targets, mask = (t.cpu().numpy().reshape(-1) for t in self._last[:3])
        # numpy, not torch: on a few hundred values each torch call costs more than its arithmetic.
        valid = mask > 0
        p, t = predictions[valid].astype(np.float64), targets[valid].astype(np.float64)
        sp, st = p.sum(), t.sum()
        self._window.append((p.size, sp, st, p @ p, t @ t, p @ t))
        self._latest = (self._last[3], p.size, valid.size, sp, st)
        self._last = None

    def summarise(self) -> dict[str, float] | None:
        """Statistics of the latest update (None if no update ended since the last call)."""
        if self._latest is None:
            return None
        loss, n, steps, sp, st = self._latest
        self._latest = None
        stats = {
            "tp_loss": loss.item(),
            "tp_prediction_mean": float(sp / n) if n else 0.0,
            "tp_target_mean": float(st / n) if n else 0.0,
            "tp_valid_fraction": n / steps if steps else 0.0,
        }
        # Pearson correlation over the valid steps of the last `window` updates, when both vary.
        correlation = _pooled_pearson(np.sum(self._window, axis=0))
        if correlation is not None:
            stats["tp_prediction_target_corr"] = correlation
        return stats
