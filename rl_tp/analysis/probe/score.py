"""How well a predictor of the TP target does on held-out episodes, with 95% bootstrap intervals over episodes.

The steps of one episode are not independent samples (neighbouring steps
share almost everything), so the episode is the unit: each resample draws
the held-out episodes with replacement and pools their steps. Every score is
a ratio of per-episode sums, so a resample is a weighted sum of those
(`bootstrap_counts` @ `episode_sums`) and thousands cost nothing; all
predictors share the same resamples, so their intervals are comparable.

- `mse`: the mean squared error per step.
- `r2`: `1 - SSE / SSE_constant`, the constant being the mean target of the
  *fit* episodes, the best constant one could choose without seeing the
  held-out ones: that constant scores exactly 0, and a predictor below 0 does
  worse than it.
- `pearson`: the correlation of prediction and target over the pooled steps;
  undefined (None) for a prediction that does not vary.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

CONFIDENCE = 0.95
DEGENERATE = 1e-12
"""A variance per step below this is taken as none (a constant prediction has no correlation)."""


@dataclass(frozen=True)
class Score:
    """A held-out score and its 95% interval over episodes (NaN where undefined)."""

    value: float
    low: float
    high: float

    def to_json(self) -> dict[str, float | None]:
        return {
            name: (None if np.isnan(x) else float(x))
            for name, x in (("value", self.value), ("ci_low", self.low), ("ci_high", self.high))
        }


def episode_sums(predictions: Sequence[np.ndarray], targets: Sequence[np.ndarray], constant: float) -> np.ndarray:
    """Per episode, the sums every score is made of: `[episodes, 8]`, the columns steps, sum y, sum y^2,
    sum p, sum p^2, sum p*y, the squared error of p and that of the constant (p: prediction, y: target)."""
    rows = []
    for p, y in zip(predictions, targets, strict=True):
        p, y = np.asarray(p, dtype=np.float64), np.asarray(y, dtype=np.float64)
        rows.append([p.size, y.sum(), y @ y, p.sum(), p @ p, p @ y, ((p - y) ** 2).sum(), ((constant - y) ** 2).sum()])
    return np.asarray(rows, dtype=np.float64)


def bootstrap_counts(episodes: int, resamples: int, rng: np.random.Generator) -> np.ndarray:
    """How often each episode is drawn in each resample: `[resamples, episodes]`."""
    return rng.multinomial(episodes, np.full(episodes, 1.0 / episodes), size=resamples).astype(np.float64)


def _scores(sums: np.ndarray) -> dict[str, np.ndarray]:
    """mse, r2 and pearson from pooled `episode_sums` (`[..., 8]`)."""
    n, y, yy, p, pp, py, sse, sse_constant = np.moveaxis(sums, -1, 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        var_p, var_y = pp - p * p / n, yy - y * y / n
        defined = (var_p > DEGENERATE * n) & (var_y > DEGENERATE * n)
        pearson = np.where(defined, (py - p * y / n) / np.sqrt(np.abs(var_p * var_y)), np.nan)
        r2 = np.where(sse_constant > 0, 1.0 - sse / sse_constant, np.nan)
        return {"mse": sse / n, "r2": r2, "pearson": pearson}


def score(sums: np.ndarray, counts: np.ndarray) -> dict[str, Score]:
    """Each score of the held-out episodes (`sums`: their `episode_sums`) and its percentile interval over the
    resamples `counts`."""
    point = _scores(sums.sum(axis=0))
    resampled = _scores(counts @ sums)
    tail = 100 * (1 - CONFIDENCE) / 2
    result = {}
    for name, value in point.items():
        draws = resampled[name][~np.isnan(resampled[name])]
        low, high = np.percentile(draws, [tail, 100 - tail]) if draws.size else (np.nan, np.nan)
        result[name] = Score(float(value), float(low), float(high))
    return result
