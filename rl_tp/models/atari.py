"""`paper_atari`: the A3C-TP paper's Atari network.

Four conv layers (32 5x5, 32 5x5, 64 4x4, 64 3x3; stride 1, "same" padding,
ReLU), each followed by 2x2 max pooling as in the authors' implementation,
then LSTM(128). It reads single (1, 80, 80) grayscale frames
(`rl_tp.envs.atari`); the LSTM, not frame stacking, carries the history.
80x80 -> 40 -> 20 -> 10 -> 5, so the LSTM's input is 5*5*64 = 1600.
"""

from __future__ import annotations

from rl_tp.models.catalog import PaperNetwork, PaperNetworkCatalog

ATARI_CONV_CHANNELS = (32, 32, 64, 64)
ATARI_KERNEL_SIZES = (5, 5, 4, 3)
ATARI_POOL_SIZE = 2


class PaperAtariCatalog(PaperNetworkCatalog):
    """Conv(32,5)-pool, Conv(32,5)-pool, Conv(64,4)-pool, Conv(64,3)-pool, LSTM(128)."""

    network = PaperNetwork(
        "paper_atari", ATARI_CONV_CHANNELS, ATARI_KERNEL_SIZES, input_rank=3, pool_size=ATARI_POOL_SIZE, lstm=True
    )
