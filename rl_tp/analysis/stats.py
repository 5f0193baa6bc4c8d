"""The statistics behind the figures and the summary, each a small pure function.

Choices (also in the README): the moving average is trailing, over the last
`window` episodes (fewer at the start, as a running mean); confidence
intervals are percentile bootstraps over seeds (scipy's `bootstrap`,
10,000 resamples, independent resampling of each arm for differences and for
the probability of improvement); TP-vs-baseline tests are Welch's t-test
(unequal variances). With fewer than `MIN_SEEDS` seeds in an arm none of
these mean anything, and the summary says so.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd
from scipy import stats as scipy_stats

from rl_tp.analysis.defaults import BOOTSTRAP_RESAMPLES

CONFIDENCE = 0.95
MIN_SEEDS = 3
"""Fewer seeds per arm than this: intervals and p-values are reported but called inconclusive."""
FINAL_FRACTION = 0.1
"""Final performance: the mean return over the last 10% of a trial's episodes."""


def moving_average(values: Sequence[float], window: int) -> np.ndarray:
    """Trailing mean over the last `window` values (the first ones average what exists so far)."""
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    return pd.Series(np.asarray(values, dtype=float)).rolling(window, min_periods=1).mean().to_numpy()


def final_performance(returns: Sequence[float], fraction: float = FINAL_FRACTION) -> float:
    """Mean of the last `fraction` of the episode returns (at least one episode); NaN if none."""
    values = np.asarray(returns, dtype=float)
    if values.size == 0:
        return float("nan")
    count = max(1, int(np.ceil(fraction * values.size)))
    return float(values[-count:].mean())


def area_under_curve(x: Sequence[float], y: Sequence[float]) -> float:
    """Trapezoidal area under y(x), divided by the x span: the curve's mean height.

    Normalising by the span makes trials of different lengths comparable (a
    constant curve at c has AUC c); NaN for fewer than two distinct x.
    """
    x_values, y_values = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    span = x_values.max() - x_values.min() if x_values.size else 0.0
    if x_values.size < 2 or span <= 0:
        return float("nan")
    return float(np.trapezoid(y_values, x_values) / span)


def steps_to_threshold(steps: Sequence[float], curve: Sequence[float], threshold: float) -> float:
    """The first step at which the curve reaches `threshold`; NaN if it never does."""
    reached = np.flatnonzero(np.asarray(curve, dtype=float) >= threshold)
    return float(np.asarray(steps, dtype=float)[reached[0]]) if reached.size else float("nan")


def _finite(values: Sequence[float]) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    return array[np.isfinite(array)]


def bootstrap_interval(
    values: Sequence[float],
    resamples: int = BOOTSTRAP_RESAMPLES,
    confidence: float = CONFIDENCE,
    rng: np.random.Generator | None = None,
    statistic: Callable[..., np.ndarray] = np.mean,
) -> tuple[float, float]:
    """Percentile-bootstrap interval of `statistic` (the mean over seeds unless told); NaNs for fewer than 2 values.

    `statistic` is vectorised as scipy's bootstrap calls it: `f(values, axis=-1)` (np.mean, np.median).
    """
    data = _finite(values)
    if data.size < 2:
        return float("nan"), float("nan")
    if np.all(data == data[0]):
        return float(data[0]), float(data[0])
    result = scipy_stats.bootstrap(
        (data,), statistic, n_resamples=resamples, confidence_level=confidence, method="percentile", random_state=rng
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


TwoSampleStatistic = Callable[..., np.ndarray]
"""`f(a, b, axis=-1)`: one value per resample of the two arms (scipy's vectorised bootstrap calls it so)."""


def two_sample_interval(
    statistic: TwoSampleStatistic,
    treatment: Sequence[float],
    control: Sequence[float],
    resamples: int = BOOTSTRAP_RESAMPLES,
    confidence: float = CONFIDENCE,
    rng: np.random.Generator | None = None,
) -> tuple[float, float]:
    """Percentile-bootstrap interval of statistic(treatment, control), arms resampled independently.

    `statistic` is `mean_difference` or `pairwise_improvement` (or any `TwoSampleStatistic`).
    NaNs for fewer than 2 values in an arm; the point itself when neither arm varies (nothing to resample).
    """
    a, b = _finite(treatment), _finite(control)
    if a.size < 2 or b.size < 2:
        return float("nan"), float("nan")
    if np.all(a == a[0]) and np.all(b == b[0]):
        point = float(statistic(a, b))
        return point, point
    result = scipy_stats.bootstrap(
        (a, b), statistic, n_resamples=resamples, confidence_level=confidence, method="percentile", random_state=rng
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


def mean_difference(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    """mean(a) - mean(b) along `axis`: the difference of two arms' mean scores."""
    return np.mean(a, axis=axis) - np.mean(b, axis=axis)


def pairwise_improvement(a: np.ndarray, b: np.ndarray, axis: int = -1) -> np.ndarray:
    """P(X > Y) + P(X = Y) / 2 over all pairs of an `a` value X and a `b` value Y (along `axis`)."""
    pairs = np.moveaxis(a, axis, -1)[..., :, None] - np.moveaxis(b, axis, -1)[..., None, :]
    return np.mean((pairs > 0) + 0.5 * (pairs == 0), axis=(-2, -1))


def std_ratio(treatment: Sequence[float], control: Sequence[float]) -> float:
    """std(treatment) / std(control) over seeds (ddof 1): how widely one arm's seeds spread against the other's.

    The paper's "lower variance" claim compares the arms' spreads over seeds; their ratio is scale-free,
    so it reads the same whatever the game's returns (below 1: less spread). inf for a control that does
    not vary, NaN where neither does or an arm has fewer than 2 values.
    """
    a, b = _finite(treatment), _finite(control)
    if a.size < 2 or b.size < 2:
        return float("nan")
    with np.errstate(divide="ignore", invalid="ignore"):
        return float(np.std(a, ddof=1) / np.std(b, ddof=1))


Stream = np.random.Generator | None
"""A bootstrap's random stream: a seeded generator gives the same table every time; None, a fresh one."""


def std_ratio_interval(
    treatment: Sequence[float], control: Sequence[float], resamples: int = BOOTSTRAP_RESAMPLES, rng: Stream = None
) -> tuple[float, float]:
    """95% percentile-bootstrap interval of `std_ratio`, arms resampled independently; NaNs for fewer than 2 values.

    With a handful of seeds some resamples repeat one value, whose std is 0, so the ratio itself
    is inf or undefined there and its percentiles are not. The percentiles are taken of
    s_t / (s_t + s_c) instead, which is in [0, 1] and rises with the ratio, and mapped back
    (p -> p / (1 - p)); only resamples where both arms repeat one value (no ratio at all) are left out.
    """
    a, b = _finite(treatment), _finite(control)
    if a.size < 2 or b.size < 2:
        return float("nan"), float("nan")
    rng = rng if rng is not None else np.random.default_rng()
    spread_a = np.std(a[rng.integers(0, a.size, (resamples, a.size))], axis=1, ddof=1)
    spread_b = np.std(b[rng.integers(0, b.size, (resamples, b.size))], axis=1, ddof=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        share = spread_a / (spread_a + spread_b)
        if np.isnan(share).all():
            point = std_ratio(a, b)
            return point, point
        tail = 100 * (1 - CONFIDENCE) / 2
        low, high = np.nanpercentile(share, [tail, 100 - tail])
        return float(low / (1 - low)), float(high / (1 - high))


def probability_of_improvement(treatment: Sequence[float], control: Sequence[float]) -> float:
    """P(X > Y), ties counted half, for X a treatment seed's score and Y a control seed's; NaN if an arm is empty.

    The probability of improvement of Agarwal et al. (2021, rliable): the
    Mann-Whitney U statistic over n*m. It asks how often TP beats the baseline,
    not by how much, so one outlying seed cannot carry it; 0.5 is no difference.
    """
    a, b = _finite(treatment), _finite(control)
    if a.size == 0 or b.size == 0:
        return float("nan")
    return float(pairwise_improvement(a, b))


def welch_p_value(treatment: Sequence[float], control: Sequence[float]) -> float:
    """Two-sided Welch t-test p-value; NaN when an arm has fewer than 2 values or no variance at all."""
    a, b = _finite(treatment), _finite(control)
    if a.size < 2 or b.size < 2 or (np.var(a) == 0 and np.var(b) == 0):
        return float("nan")
    return float(scipy_stats.ttest_ind(a, b, equal_var=False).pvalue)


def estimates(
    values: Sequence[float],
    control: Sequence[float] | None = None,
    resamples: int = BOOTSTRAP_RESAMPLES,
    rng: np.random.Generator | None = None,
) -> dict[str, float]:
    """One arm's score over seeds, and its comparison with `control` (the baseline's scores) when given.

    Keys: `mean`, `std` (ddof 1), `ci_low`/`ci_high` (bootstrap of the mean),
    `diff` (mean minus the control's), `diff_ci_low`/`diff_ci_high` and `p_value`
    (Welch); without a control the comparison is NaN. Non-finite scores (a seed
    that never reached a threshold) are left out. The bootstrap draws from
    `rng` in this order, so a seeded generator gives the same table every time.
    """
    data = np.asarray(values, dtype=float)
    finite = _finite(data)
    out = {
        "mean": float(finite.mean()) if finite.size else float("nan"),
        "std": float(finite.std(ddof=1)) if finite.size > 1 else float("nan"),
    }
    out["ci_low"], out["ci_high"] = bootstrap_interval(data, resamples, rng=rng)
    base = None if control is None else _finite(control)
    out["diff"] = out["mean"] - float(base.mean()) if base is not None and base.size else float("nan")
    out["diff_ci_low"], out["diff_ci_high"] = (
        (float("nan"),) * 2 if base is None else two_sample_interval(mean_difference, data, base, resamples, rng=rng)
    )
    out["p_value"] = float("nan") if base is None else welch_p_value(data, base)
    return out
