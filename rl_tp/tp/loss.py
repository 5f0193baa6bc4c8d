"""The TP loss and its diagnostics, shared by every learner (and A3C's workers).

`L_TP` is the mean squared error between the TP head's prediction and the
target over the batch's valid steps (TP mask times the algorithm's loss mask).
"""

from __future__ import annotations

from typing import Dict, Tuple

import torch


def tp_loss_and_stats(
    predictions: torch.Tensor, targets: torch.Tensor, mask: torch.Tensor
) -> Tuple[torch.Tensor, Dict[str, torch.Tensor]]:
    """Return the masked MSE and detached statistics for logging.

    Stats: `tp_loss`, `tp_prediction_mean`, `tp_target_mean`, `tp_valid_fraction`
    and, when prediction and target both vary, `tp_prediction_target_corr`
    (Pearson correlation over valid steps). With no valid step the loss is an
    exact zero that still depends on the head (so the graph is well-formed).
    """
    mask = mask.to(predictions.dtype)
    targets = targets.to(predictions.dtype)
    num_valid = mask.sum()
    denominator = torch.clamp(num_valid, min=1.0)
    loss = (torch.square(predictions - targets) * mask).sum() / denominator
    with torch.no_grad():
        pred_mean = (predictions * mask).sum() / denominator
        target_mean = (targets * mask).sum() / denominator
        stats = {
            "tp_loss": loss.detach(),
            "tp_prediction_mean": pred_mean,
            "tp_target_mean": target_mean,
            "tp_valid_fraction": num_valid / max(mask.numel(), 1),
        }
        pred_centered = (predictions - pred_mean) * mask
        target_centered = (targets - target_mean) * mask
        scale = torch.sqrt(pred_centered.square().sum() * target_centered.square().sum())
        if num_valid >= 2 and scale > 0:
            stats["tp_prediction_target_corr"] = (pred_centered * target_centered).sum() / scale
    return loss, stats
