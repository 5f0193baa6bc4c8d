"""Building blocks shared by the paper's network presets.

Every preset is a `PPOCatalog` subclass, so RLlib's default actor-critic
modules (PPO, IMPALA, APPO and the project's A3C) build the paper's trunk as
their shared encoder and put their usual pi and value heads -- and the TP
head -- on its output. Recurrent presets wrap the conv trunk as the
*tokenizer* of RLlib's own `RecurrentEncoderConfig`, so the LSTM is RLlib's
`TorchLSTMEncoder` and the stateful conventions (`get_initial_state`,
`STATE_IN`/`STATE_OUT`, `[B, T, ...]` inputs) that the default connectors and
`max_seq_len` rely on hold unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import gymnasium as gym
import torch
from ray.rllib.algorithms.ppo.ppo_catalog import PPOCatalog
from ray.rllib.core.columns import Columns
from ray.rllib.core.models.base import ENCODER_OUT, Encoder
from ray.rllib.core.models.configs import ModelConfig, RecurrentEncoderConfig
from ray.rllib.core.models.torch.base import TorchModel

from rl_tp.models.box_policy import BoxPolicyCatalogMixin
from rl_tp.models.init import LEAKY_RELU_GAIN, glorot_uniform_, normalized_rows_, only_linear

PAPER_LSTM_CELL_SIZE = 128

PADDINGS = ("same", "valid")
"""The conv layers' padding by torch's names ("same" keeps the input's size, "valid" pads nothing), or a tuple
of each layer's padding in elements per side."""


@dataclass
class ConvTrunkConfig(ModelConfig):
    """Conv layers (stride 1, ReLU or LeakyReLU), optional max pooling after each, flatten, optional FC.

    `input_dims` is channels-first `(C, H, W)` for 2-D convolutions, or `(L,)`
    for a feature vector that 1-D convolutions read as a length-`L` sequence
    with one channel. `padding` is "same" (the A3C-TP paper's networks: each
    layer keeps the size), "valid" (none: a k x k layer takes k - 1 off each
    side's length, as MinAtar's reference network does), or each layer's
    padding as a tuple of ints (the authors' BipedalWalker network pads its
    kernel-2 layer by 1, which lengthens the sequence by one).
    `leaky_relu_slope` replaces ReLU by LeakyReLU with that negative slope, and
    `glorot_init` draws the conv weights Glorot-uniform times LeakyReLU's gain
    (and any FC layer's Glorot-uniform) with zero biases (`rl_tp.models.init`);
    otherwise PyTorch's default initialisation.
    """

    conv_channels: tuple[int, ...] = ()
    kernel_sizes: tuple[int, ...] = ()
    pool_size: int | None = None
    dense_dim: int | None = None
    padding: str | tuple[int, ...] = "same"
    leaky_relu_slope: float | None = None
    glorot_init: bool = False

    def __post_init__(self) -> None:
        if not self.conv_channels or len(self.conv_channels) != len(self.kernel_sizes):
            raise ValueError(
                f"conv_channels {self.conv_channels} and kernel_sizes {self.kernel_sizes} must be non-empty "
                "and of the same length"
            )
        if self.input_dims is None or len(self.input_dims) not in (1, 3):
            raise ValueError(f"ConvTrunkConfig takes (C, H, W) or (L,) inputs, got input_dims={self.input_dims}")
        if isinstance(self.padding, tuple):
            if len(self.padding) != len(self.kernel_sizes) or not all(
                isinstance(p, int) and p >= 0 for p in self.padding
            ):
                raise ValueError(
                    f"padding as a tuple needs one int >= 0 per layer ({len(self.kernel_sizes)}), got {self.padding}"
                )
        elif self.padding not in PADDINGS:
            raise ValueError(f"padding must be one of {list(PADDINGS)} or a tuple of ints, got {self.padding!r}")
        if min(self.spatial_dims) < 1:
            raise ValueError(
                f"input {tuple(self.input_dims)} is too small for the layers: they leave {self.spatial_dims}"
            )

    @property
    def conv_input_shape(self) -> tuple[int, ...]:
        """Shape the first conv layer sees: a 1-D input gains a single channel."""
        return (1, *self.input_dims) if len(self.input_dims) == 1 else tuple(self.input_dims)

    @property
    def spatial_dims(self) -> tuple[int, ...]:
        """The conv output's sizes, channels left out: "same" keeps them, "valid" takes k - 1 off, a pool divides."""
        sizes = self.conv_input_shape[1:]
        for kernel_size, padding in zip(self.kernel_sizes, self.layer_paddings, strict=True):
            if padding != "same":
                per_side = 0 if padding == "valid" else padding
                sizes = tuple(size + 2 * per_side - (kernel_size - 1) for size in sizes)
            sizes = tuple(size // (self.pool_size or 1) for size in sizes)
        return sizes

    @property
    def layer_paddings(self) -> tuple[str | int, ...]:
        """Each layer's padding as torch's Conv takes it: "same", "valid", or elements per side."""
        return self.padding if isinstance(self.padding, tuple) else (self.padding,) * len(self.kernel_sizes)

    @property
    def flat_dim(self) -> int:
        """Size of the flattened conv output."""
        return self.conv_channels[-1] * math.prod(self.spatial_dims)

    @property
    def output_dims(self) -> tuple[int]:
        return (self.dense_dim or self.flat_dim,)

    def build(self, framework: str = "torch") -> TorchConvTrunk:
        if framework != "torch":
            raise ValueError(f"ConvTrunkConfig builds torch models only, got framework={framework!r}")
        return TorchConvTrunk(self)


class TorchConvTrunk(TorchModel, Encoder):
    """The conv stack described by a `ConvTrunkConfig`, as an RLlib encoder (`OBS` -> `ENCODER_OUT`)."""

    def __init__(self, config: ConvTrunkConfig) -> None:
        TorchModel.__init__(self, config)
        Encoder.__init__(self, config)
        one_dimensional = len(config.input_dims) == 1
        conv_class = torch.nn.Conv1d if one_dimensional else torch.nn.Conv2d
        pool_class = torch.nn.MaxPool1d if one_dimensional else torch.nn.MaxPool2d
        layers = []
        in_channels = config.conv_input_shape[0]
        for out_channels, kernel_size, padding in zip(
            config.conv_channels, config.kernel_sizes, config.layer_paddings, strict=True
        ):
            conv = conv_class(in_channels, out_channels, kernel_size, stride=1, padding=padding)
            if config.glorot_init:
                glorot_uniform_(conv, gain=LEAKY_RELU_GAIN)
            layers += [conv, _activation(config)]
            if config.pool_size:
                layers.append(pool_class(config.pool_size))
            in_channels = out_channels
        layers.append(torch.nn.Flatten())
        if config.dense_dim:
            dense = torch.nn.Linear(config.flat_dim, config.dense_dim)
            if config.glorot_init:
                glorot_uniform_(dense)
            layers += [dense, _activation(config)]
        self.net = torch.nn.Sequential(*layers)
        self._conv_input_shape = config.conv_input_shape

    def _forward(self, inputs: dict, **kwargs) -> dict:
        obs = inputs[Columns.OBS].float()
        obs = obs.reshape(obs.shape[0], *self._conv_input_shape)
        return {ENCODER_OUT: self.net(obs)}


def _activation(config: ConvTrunkConfig) -> torch.nn.Module:
    if config.leaky_relu_slope is None:
        return torch.nn.ReLU()
    return torch.nn.LeakyReLU(config.leaky_relu_slope)


def paper_lstm_config(
    observation_space: gym.Space, tokenizer: ModelConfig, zero_biases: bool = False
) -> RecurrentEncoderConfig:
    """RLlib's LSTM(128) encoder reading the outputs of `tokenizer` (one step of history per frame).

    `zero_biases` starts the LSTM's biases at 0 (the authors' init; its weights keep torch's).
    """
    return RecurrentEncoderConfig(
        input_dims=observation_space.shape,
        recurrent_layer_type="lstm",
        hidden_dim=PAPER_LSTM_CELL_SIZE,
        num_layers=1,
        batch_major=True,
        tokenizer_config=tokenizer,
        hidden_bias_initializer="zeros_" if zero_biases else None,
    )


TRUNK_FIELDS = ("conv_channels", "kernel_sizes", "pool_size", "dense_dim", "padding", "leaky_relu_slope")
"""The fields a `PaperNetwork` and its `ConvTrunkConfig` share, under the same names."""

_READS = {3: "channels-first (C, H, W) observations", 1: "a 1-D feature vector"}
"""What a network reads, by the rank of its observations (for the error on a wrong rank)."""


@dataclass(frozen=True)
class PaperNetwork:
    """One of the paper's networks as data (its conv trunk, and whether LSTM(128) follows it).

    As data, every preset's observations are checked and its encoder built by the same code.
    """

    name: str  # the preset's name, for the error on a wrong observation rank
    conv_channels: tuple[int, ...]
    kernel_sizes: tuple[int, ...]
    input_rank: int  # a key of _READS
    pool_size: int | None = None
    dense_dim: int | None = None
    lstm: bool = False
    padding: str | tuple[int, ...] = "same"  # one of PADDINGS, or each layer's padding
    leaky_relu_slope: float | None = None  # None: ReLU
    authors_init: bool = False  # the authors' initialisation (rl_tp.models.init), else PyTorch's default

    def encoder_config(self, observation_space: gym.Space) -> ModelConfig:
        """The encoder for observations from `observation_space`: the conv trunk, wrapped in the LSTM if any."""
        shape = observation_space.shape
        if len(shape) != self.input_rank:
            raise ValueError(f"{self.name} reads {_READS[self.input_rank]}, got observation shape {shape}")
        layers = {name: getattr(self, name) for name in TRUNK_FIELDS}
        trunk = ConvTrunkConfig(input_dims=shape, glorot_init=self.authors_init, **layers)
        return paper_lstm_config(observation_space, trunk, zero_biases=self.authors_init) if self.lstm else trunk


HEAD_NORMS = {"pi": 0.01, "vf": 1.0, "tp": 1.0}
"""The authors' initial length of each output unit's weight vector, per head (`normalized_rows_`)."""


class PaperNetworkCatalog(BoxPolicyCatalogMixin, PPOCatalog):
    """A `PPOCatalog` whose shared encoder is one of the paper's networks.

    Subclasses say which network in `network`; RLlib's heads (categorical or
    diagonal-Gaussian pi, or the `box_policy` the model config names; linear value)
    are built on its output. A network with `authors_init` draws its heads' weights
    as the authors do (`HEAD_NORMS`), the TP head's too (`build_tp_head`).
    """

    network: ClassVar[PaperNetwork]

    def build_pi_head(self, framework: str) -> TorchModel:
        return self._initialised(super().build_pi_head(framework), HEAD_NORMS["pi"])

    def build_vf_head(self, framework: str) -> TorchModel:
        return self._initialised(super().build_vf_head(framework), HEAD_NORMS["vf"])

    def build_tp_head(self) -> torch.nn.Linear:
        """The TP head's linear layer (the hook `rl_tp.tp.module` calls where a catalog has one)."""
        return self._initialised(torch.nn.Linear(self.latent_dims[0], 1), HEAD_NORMS["tp"])

    def _initialised(self, head: torch.nn.Module, norm: float) -> torch.nn.Module:
        if self.network.authors_init:
            normalized_rows_(only_linear(head), norm)
        return head

    @classmethod
    def paper_encoder_config(cls, observation_space: gym.Space) -> ModelConfig:
        """The paper's encoder for observations from `observation_space`."""
        return cls.network.encoder_config(observation_space)

    @classmethod
    def _get_encoder_config(
        cls,
        observation_space: gym.Space,
        model_config_dict: dict,
        action_space: gym.Space = None,
    ) -> ModelConfig:
        if not isinstance(observation_space, gym.spaces.Box):
            raise ValueError(f"{cls.__name__} needs a Box observation space, got {observation_space}")
        return cls.paper_encoder_config(observation_space)
