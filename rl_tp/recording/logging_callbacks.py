"""Optional experiment trackers (`logging: {wandb: {...}, mlflow: {...}}`) via Tune's callbacks.

The schema already refused a tracker whose package is missing; the options
are passed unchanged to Ray's `WandbLoggerCallback` / `MLflowLoggerCallback`.
"""

from __future__ import annotations

from typing import Any


def logger_callbacks(logging: dict[str, dict[str, Any]]) -> list[Any]:
    callbacks: list[Any] = []
    if "wandb" in logging:
        from ray.air.integrations.wandb import WandbLoggerCallback

        callbacks.append(WandbLoggerCallback(**logging["wandb"]))
    if "mlflow" in logging:
        from ray.air.integrations.mlflow import MLflowLoggerCallback

        callbacks.append(MLflowLoggerCallback(**logging["mlflow"]))
    return callbacks
