"""`tp_targets`: y_i = min(1, i / N), masked while N is unknown."""

import numpy as np
import pytest

from rl_tp.tp import tp_targets


def test_targets_are_index_over_n():
    targets, mask = tp_targets(np.arange(0, 11), 10.0)
    np.testing.assert_allclose(targets, np.arange(11) / 10.0, rtol=0, atol=1e-7)
    np.testing.assert_array_equal(mask, np.ones(11))
    assert targets.dtype == np.float32 and mask.dtype == np.float32
    assert targets[0] == 0.0  # The observation at reset has index 0.


def test_targets_clip_at_one_by_default_and_not_when_asked():
    index = np.array([5, 10, 15, 30])
    clipped, _ = tp_targets(index, 10.0)
    np.testing.assert_allclose(clipped, [0.5, 1.0, 1.0, 1.0])
    unclipped, _ = tp_targets(index, 10.0, clip=False)
    np.testing.assert_allclose(unclipped, [0.5, 1.0, 1.5, 3.0])


@pytest.mark.parametrize("unknown", [None, 0.0, float("nan")])
def test_unknown_n_masks_everything(unknown):
    targets, mask = tp_targets(np.arange(7), unknown)
    assert mask.shape == (7,) and not mask.any()
    assert not targets.any()


def test_shape_is_preserved():
    index = np.arange(12).reshape(3, 4)
    targets, mask = tp_targets(index, 4.0)
    assert targets.shape == (3, 4) and mask.shape == (3, 4)
    assert targets[0, 2] == pytest.approx(0.5)
