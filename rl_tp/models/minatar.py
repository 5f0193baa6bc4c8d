"""`minatar`: the network of MinAtar's reference agents (Young & Tian, 2019).

One conv layer of 16 3x3 filters (stride 1, ReLU, **no padding**, as in
MinAtar's reference DQN and actor-critic), flattened, then FC(128) with ReLU.
It reads MinAtar's channels-first (C, 10, 10) planes (`rl_tp.envs.minatar`;
C is 4 to 10 by game): without padding 10x10 -> 8x8, so the FC layer's
input is 16*8*8 = 1024. Feed-forward, as MinAtar's agents: a MinAtar state
has trail, speed or direction planes, so one frame shows where things move.
"""

from __future__ import annotations

from rl_tp.models.catalog import PaperNetwork, PaperNetworkCatalog

MINATAR_CONV_CHANNELS = (16,)
MINATAR_KERNEL_SIZES = (3,)
MINATAR_PADDING = "valid"
MINATAR_DENSE_DIM = 128


class MinAtarCatalog(PaperNetworkCatalog):
    """Conv(16,3) without padding, FC(128)."""

    network = PaperNetwork(
        "minatar",
        MINATAR_CONV_CHANNELS,
        MINATAR_KERNEL_SIZES,
        input_rank=3,
        dense_dim=MINATAR_DENSE_DIM,
        padding=MINATAR_PADDING,
    )
