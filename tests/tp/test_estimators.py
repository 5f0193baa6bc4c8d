"""The estimators of N: running mean of the last `window` lengths, or an EMA."""

import pytest

from rl_tp.tp.estimators import ExponentialMovingAverage, RunningMean, make_estimator


def test_running_mean_keeps_the_last_window_lengths():
    estimator = RunningMean(window=100)
    assert estimator.value() is None
    estimator.add(range(1, 151))  # 1..150: the last 100 are 51..150.
    assert estimator.value() == pytest.approx(sum(range(51, 151)) / 100)
    assert estimator.total_reported == 150


def test_running_mean_state_round_trip():
    estimator = RunningMean(window=3)
    estimator.add([4, 5, 6, 7])
    restored = RunningMean(window=3)
    restored.set_state(estimator.get_state())
    assert restored.value() == pytest.approx(6.0)
    restored.add([10])
    assert restored.value() == pytest.approx((6 + 7 + 10) / 3)


def test_ema_with_decay_099():
    estimator = ExponentialMovingAverage(0.99)
    estimator.add([100])
    assert estimator.value() == 100.0
    estimator.add([200])
    assert estimator.value() == pytest.approx(0.99 * 100 + 0.01 * 200)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"estimator": "median"}, "estimator must be one of"),
        ({"window": 0}, "window"),
        ({"estimator": "ema", "ema_decay": 1.0}, "ema_decay"),
    ],
)
def test_bad_options_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        make_estimator(**kwargs)
