"""The TP loss and its diagnostics, shared by every learner (and A3C's workers).

`L_TP` is the mean squared error between the TP head's prediction and the
target over the batch's valid steps (TP mask times the algorithm's loss mask).

The diagnostics cost nothing on the loss path: `TPStatistics.observe` only
keeps references to the last minibatch's detached tensors, and `summarise`
reduces them once per update (PPO's many minibatch steps, or one A3C rollout,
make one update). The prediction-target correlation over one short batch
says little (a 20-step A3C rollout covers a sliver of an episode), so it is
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


def _pearson(x: np.ndarray, y: np.ndarray) -> float | None:
    if x.size < 2:
        return None
    x, y = x - x.mean(), y - y.mean()
    scale = np.sqrt((x * x).sum() * (y * y).sum())
    return float((x * y).sum() / scale) if scale > 0 else None


class TPStatistics:
    """One module's TP diagnostics: the last batch of each update, the correlation over a window of updates."""

    def __init__(self, window: int = DEFAULT_CORRELATION_WINDOW) -> None:
        self._last: tuple[torch.Tensor, ...] | None = None
        self._window = collections.deque(maxlen=window)  # (valid predictions, valid targets) per update

    def observe(self, predictions: torch.Tensor, targets: torch.Tensor, mask: torch.Tensor, loss: torch.Tensor) -> None:
        """Remember this minibatch (no computation: the update's last one is summarised)."""
        self._last = (predictions.detach(), targets.detach(), mask.detach(), loss.detach())

    def summarise(self) -> dict[str, float] | None:
        """Statistics of the update just finished (None if TP saw no batch since the last call)."""
        if self._last is None:
            return None
        predictions, targets, mask = (t.cpu().numpy().astype(np.float64).reshape(-1) for t in self._last[:3])
        loss = self._last[3].item()
        self._last = None
        valid = mask > 0
        predictions, targets = predictions[valid], targets[valid]
        stats = {
            "tp_loss": loss,
            "tp_prediction_mean": float(predictions.mean()) if valid.any() else 0.0,
            "tp_target_mean": float(targets.mean()) if valid.any() else 0.0,
            "tp_valid_fraction": float(valid.mean()) if valid.size else 0.0,
        }
        # Pearson correlation over the valid steps of the last `window` updates, when both vary.
        self._window.append((predictions, targets))
        correlation = _pearson(
            np.concatenate([p for p, _ in self._window]), np.concatenate([t for _, t in self._window])
        )
        if correlation is not None:
            stats["tp_prediction_target_corr"] = correlation
        return stats
