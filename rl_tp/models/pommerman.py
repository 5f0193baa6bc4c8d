"""`paper_pommerman`: the paper's Pommerman network.

Four conv layers of 32 3x3 filters (stride 1, padding 1, ReLU, no pooling)
on the 22 channels-first 8x8 feature planes, flattened to 32*8*8 = 2048,
then FC(128) with ReLU. Feed-forward: no LSTM.
"""

from __future__ import annotations

from rl_tp.models.catalog import PaperNetwork, PaperNetworkCatalog

POMMERMAN_CONV_CHANNELS = (32, 32, 32, 32)
POMMERMAN_KERNEL_SIZES = (3, 3, 3, 3)
POMMERMAN_DENSE_DIM = 128


class PaperPommermanCatalog(PaperNetworkCatalog):
    """4 x Conv(32,3), FC(128)."""

    network = PaperNetwork(
        "paper_pommerman", POMMERMAN_CONV_CHANNELS, POMMERMAN_KERNEL_SIZES, input_rank=3, dense_dim=POMMERMAN_DENSE_DIM
    )
