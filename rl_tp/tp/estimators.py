"""Estimators of N, the typical episode length that scales the TP targets.

`RunningMean` over the last `window` completed episodes is the paper's choice
and the default; `ExponentialMovingAverage` (decay 0.99) is the alternative
the authors mention. Both are plain Python so they can be tested without Ray
and checkpointed as small dicts.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from typing import Any

from rl_tp.tp.options import check_tp_option


class RunningMean:
    """Mean length of the most recent `window` completed episodes."""

    def __init__(self, window: int = 100) -> None:
        self.window = check_tp_option("window", window)
        self._lengths: deque = deque(maxlen=self.window)
        self._total_reported = 0

    def add(self, lengths: Iterable[float]) -> None:
        for length in lengths:
            self._lengths.append(float(length))
            self._total_reported += 1

    def value(self) -> float | None:
        return sum(self._lengths) / len(self._lengths) if self._lengths else None

    @property
    def total_reported(self) -> int:
        return self._total_reported

    def get_state(self) -> dict[str, Any]:
        return {
            "kind": "mean",
            "window": self.window,
            "lengths": list(self._lengths),
            "total_reported": self._total_reported,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        self._lengths = deque((float(x) for x in state["lengths"]), maxlen=self.window)
        self._total_reported = int(state.get("total_reported", len(self._lengths)))


class ExponentialMovingAverage:
    """`N <- decay * N + (1 - decay) * length`, started at the first length."""

    def __init__(self, decay: float = 0.99) -> None:
        self.decay = check_tp_option("ema_decay", decay)
        self._value: float | None = None
        self._total_reported = 0

    def add(self, lengths: Iterable[float]) -> None:
        for length in lengths:
            length = float(length)
            self._value = length if self._value is None else self.decay * self._value + (1.0 - self.decay) * length
            self._total_reported += 1

    def value(self) -> float | None:
        return self._value

    @property
    def total_reported(self) -> int:
        return self._total_reported

    def get_state(self) -> dict[str, Any]:
        return {"kind": "ema", "decay": self.decay, "value": self._value, "total_reported": self._total_reported}

    def set_state(self, state: dict[str, Any]) -> None:
        self._value = state["value"]
        self._total_reported = int(state.get("total_reported", 0))


def make_estimator(estimator: str = "mean", window: int = 100, ema_decay: float = 0.99):
    """Build the estimator named `estimator` ("mean" or "ema")."""
    if check_tp_option("estimator", estimator) == "mean":
        return RunningMean(window)
    return ExponentialMovingAverage(ema_decay)
