"""`paper_atari`: the A3C-TP paper's Atari network.

Four conv layers (32 5x5, 32 5x5, 64 4x4, 64 3x3; stride 1, "same" padding,
ReLU), each followed by 2x2 max pooling as in the authors' implementation,
then LSTM(128). It reads single (1, 80, 80) grayscale frames
(`rl_tp.envs.atari`); the LSTM, not frame stacking, carries the history.
80x80 -> 40 -> 20 -> 10 -> 5, so the LSTM's input is 5*5*64 = 1600.
"""

from __future__ import annotations

import gymnasium as gym
from ray.rllib.core.models.configs import RecurrentEncoderConfig

from rl_tp.models.catalog import ConvTrunkConfig, PaperNetworkCatalog, paper_lstm_config

ATARI_CONV_CHANNELS = (32, 32, 64, 64)
ATARI_KERNEL_SIZES = (5, 5, 4, 3)
ATARI_POOL_SIZE = 2


class PaperAtariCatalog(PaperNetworkCatalog):
    """Conv(32,5)-pool, Conv(32,5)-pool, Conv(64,4)-pool, Conv(64,3)-pool, LSTM(128)."""

    @classmethod
    def paper_encoder_config(cls, observation_space: gym.Space) -> RecurrentEncoderConfig:
        if len(observation_space.shape) != 3:
            raise ValueError(f"paper_atari reads channels-first frames (C, H, W), got {observation_space.shape}")
        tokenizer = ConvTrunkConfig(
            input_dims=observation_space.shape,
            conv_channels=ATARI_CONV_CHANNELS,
            kernel_sizes=ATARI_KERNEL_SIZES,
            pool_size=ATARI_POOL_SIZE,
        )
        return paper_lstm_config(observation_space, tokenizer)
