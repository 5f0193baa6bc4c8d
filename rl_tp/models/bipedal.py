"""`paper_bipedal`: the paper's 1-D conv + LSTM(128) network for BipedalWalker-v3.

The 24 observation features are read as a length-24 sequence with one
channel: two Conv1d layers of 32 filters (kernel 3, stride 1, padding 1,
ReLU, no pooling), flattened to 32*24 = 768, then LSTM(128). The policy is
RLlib's diagonal Gaussian for Box action spaces (a linear head giving the
mean and log std of each of the 4 joints' torques).
"""

from __future__ import annotations

from rl_tp.models.catalog import PaperNetwork, PaperNetworkCatalog

BIPEDAL_CONV_CHANNELS = (32, 32)
BIPEDAL_KERNEL_SIZES = (3, 3)


class PaperBipedalCatalog(PaperNetworkCatalog):
    """Conv1d(32,3), Conv1d(32,3), LSTM(128) on a 1-D feature vector."""

    network = PaperNetwork("paper_bipedal", BIPEDAL_CONV_CHANNELS, BIPEDAL_KERNEL_SIZES, input_rank=1, lstm=True)
