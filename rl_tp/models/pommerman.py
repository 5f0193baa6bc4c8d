"""`paper_pommerman`: the paper's Pommerman network.

Four conv layers of 32 3x3 filters (stride 1, padding 1, ReLU, no pooling)
on the 22 channels-first 8x8 feature planes, flattened to 32*8*8 = 2048,
then FC(128) with ReLU. Feed-forward: no LSTM.
"""

from __future__ import annotations

import gymnasium as gym

from rl_tp.models.catalog import ConvTrunkConfig, PaperNetworkCatalog

POMMERMAN_CONV_CHANNELS = (32, 32, 32, 32)
POMMERMAN_KERNEL_SIZES = (3, 3, 3, 3)
POMMERMAN_DENSE_DIM = 128


class PaperPommermanCatalog(PaperNetworkCatalog):
    """4 x Conv(32,3), FC(128)."""

    @classmethod
    def paper_encoder_config(cls, observation_space: gym.Space) -> ConvTrunkConfig:
        if len(observation_space.shape) != 3:
            raise ValueError(
                f"paper_pommerman reads channels-first feature planes (C, H, W), got {observation_space.shape}"
            )
        return ConvTrunkConfig(
            input_dims=observation_space.shape,
            conv_channels=POMMERMAN_CONV_CHANNELS,
            kernel_sizes=POMMERMAN_KERNEL_SIZES,
            dense_dim=POMMERMAN_DENSE_DIM,
        )
