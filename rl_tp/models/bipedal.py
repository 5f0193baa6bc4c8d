"""`paper_bipedal`: the paper's 1-D conv + LSTM(128) network for BipedalWalker-v3.

The 24 observation features are read as a length-24 sequence with one
channel: two Conv1d layers of 32 filters (kernel 3, stride 1, padding 1,
ReLU, no pooling), flattened to 32*24 = 768, then LSTM(128). The policy is
RLlib's diagonal Gaussian for Box action spaces (a linear head giving the
mean and log std of each of the 4 joints' torques).
"""

from __future__ import annotations

import gymnasium as gym
from ray.rllib.core.models.configs import RecurrentEncoderConfig

from rl_tp.models.catalog import ConvTrunkConfig, PaperNetworkCatalog, paper_lstm_config

BIPEDAL_CONV_CHANNELS = (32, 32)
BIPEDAL_KERNEL_SIZES = (3, 3)


class PaperBipedalCatalog(PaperNetworkCatalog):
    """Conv1d(32,3), Conv1d(32,3), LSTM(128) on a 1-D feature vector."""

    @classmethod
    def paper_encoder_config(cls, observation_space: gym.Space) -> RecurrentEncoderConfig:
        if len(observation_space.shape) != 1:
            raise ValueError(
                f"paper_bipedal reads a 1-D feature vector, got observation shape {observation_space.shape}"
            )
        tokenizer = ConvTrunkConfig(
            input_dims=observation_space.shape,
            conv_channels=BIPEDAL_CONV_CHANNELS,
            kernel_sizes=BIPEDAL_KERNEL_SIZES,
        )
        return paper_lstm_config(observation_space, tokenizer)
