"""Each paper network builds as the TP module, runs on its domain's observations and has the paper's layers."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.distribution.torch.torch_distribution import TorchCategorical, TorchDiagGaussian

from rl_tp.envs.atari import PaperAtariEnv
from rl_tp.models import MinAtarCatalog, PaperAtariCatalog, PaperBipedalCatalog, PaperPommermanCatalog
from rl_tp.models.catalog import ConvTrunkConfig
from rl_tp.tp.module import TPPPOTorchRLModule

MODEL_CONFIG = {"vf_share_layers": True, "head_fcnet_hiddens": []}


def build_tp_module(catalog_class, observation_space, action_space):
    return TPPPOTorchRLModule(
        observation_space=observation_space,
        action_space=action_space,
        model_config=MODEL_CONFIG,
        catalog_class=catalog_class,
    )


def layers(module, layer_class):
    return [m for m in module.encoder.modules() if isinstance(m, layer_class)]


def conv_shapes(module, conv_class):
    return [(c.in_channels, c.out_channels, c.kernel_size, c.stride, c.padding) for c in layers(module, conv_class)]


def num_parameters(module):
    return sum(p.numel() for p in module.parameters())


def initial_state(module, batch_size):
    return {k: torch.stack([v] * batch_size) for k, v in module.get_initial_state().items()}


@pytest.fixture(scope="module")
def pong_env():
    env = PaperAtariEnv("Pong")
    yield env
    env.close()


@pytest.fixture(scope="module")
def pong_frames(pong_env):
    """Eight consecutive real Pong observations, shaped [B=2, T=4, 1, 80, 80]."""
    obs, _ = pong_env.reset(seed=3)
    frames = [obs]
    for action in [0, 2, 3, 2, 3, 0, 2]:
        frames.append(pong_env.step(action)[0])
    return torch.from_numpy(np.stack(frames)).reshape(2, 4, 1, 80, 80)


@pytest.fixture(scope="module")
def atari_module(pong_env):
    torch.manual_seed(0)
    return build_tp_module(PaperAtariCatalog, pong_env.observation_space, pong_env.action_space)


def test_paper_atari_layers(atari_module):
    assert conv_shapes(atari_module, torch.nn.Conv2d) == [
        (1, 32, (5, 5), (1, 1), "same"),
        (32, 32, (5, 5), (1, 1), "same"),
        (32, 64, (4, 4), (1, 1), "same"),
        (64, 64, (3, 3), (1, 1), "same"),
    ]
    assert [p.kernel_size for p in layers(atari_module, torch.nn.MaxPool2d)] == [2, 2, 2, 2]
    assert len(layers(atari_module, torch.nn.ReLU)) == 4
    (lstm,) = layers(atari_module, torch.nn.LSTM)
    assert (lstm.input_size, lstm.hidden_size, lstm.num_layers, lstm.batch_first) == (1600, 128, 1, True)
    convs_and_pools = atari_module.encoder.encoder.tokenizer.net[:-1]
    assert convs_and_pools(torch.zeros(3, 1, 80, 80)).shape == (3, 64, 5, 5)
    assert atari_module.catalog.latent_dims == (128,)
    conv_params = (25 * 1 * 32 + 32) + (25 * 32 * 32 + 32) + (16 * 32 * 64 + 64) + (9 * 64 * 64 + 64)
    lstm_params = 4 * 128 * (1600 + 128) + 2 * 4 * 128
    heads = (128 * 6 + 6) + (128 + 1) + (128 + 1)  # pi, value, TP
    assert num_parameters(atari_module) == conv_params + lstm_params + heads == 983_016


def test_paper_atari_forward_train_on_pong_frames(atari_module, pong_frames):
    assert atari_module.is_stateful()
    state_in = initial_state(atari_module, 2)
    out = atari_module.forward_train({Columns.OBS: pong_frames, Columns.STATE_IN: state_in})
    assert out[Columns.ACTION_DIST_INPUTS].shape == (2, 4, 6)
    assert out[Columns.EMBEDDINGS].shape == (2, 4, 128)
    assert {k: v.shape for k, v in out[Columns.STATE_OUT].items()} == {"h": (2, 1, 128), "c": (2, 1, 128)}
    assert atari_module.compute_values({}, embeddings=out[Columns.EMBEDDINGS]).shape == (2, 4)
    predictions = out["tp_predictions"]
    assert predictions.shape == (2, 4) and bool(((predictions > 0) & (predictions < 1)).all())
    assert atari_module.get_train_action_dist_cls() is TorchCategorical


def test_paper_atari_lstm_carries_history_across_calls(atari_module, pong_frames):
    """One [B, 4] call equals four [B, 1] calls chained through STATE_OUT -> STATE_IN."""
    with torch.no_grad():
        whole = atari_module.forward_train({Columns.OBS: pong_frames, Columns.STATE_IN: initial_state(atari_module, 2)})
        state, stepwise = initial_state(atari_module, 2), []
        for t in range(4):
            out = atari_module.forward_train({Columns.OBS: pong_frames[:, t : t + 1], Columns.STATE_IN: state})
            stepwise.append(out[Columns.EMBEDDINGS])
            state = out[Columns.STATE_OUT]
    torch.testing.assert_close(torch.cat(stepwise, dim=1), whole[Columns.EMBEDDINGS])
    # The history matters: the last frame alone, from a fresh state, encodes differently.
    with torch.no_grad():
        alone = atari_module.forward_train(
            {Columns.OBS: pong_frames[:, 3:4], Columns.STATE_IN: initial_state(atari_module, 2)}
        )
    assert not torch.allclose(alone[Columns.EMBEDDINGS][:, 0], whole[Columns.EMBEDDINGS][:, 3])


def bipedal_observations(steps: int = 5) -> tuple[gym.Env, list[np.ndarray]]:
    env = gym.make("rl_tp/PaperBipedalWalker-v0")
    obs, _ = env.reset(seed=0)
    env.action_space.seed(0)
    observations = [obs]
    for _ in range(steps):
        observations.append(env.step(env.action_space.sample())[0])
    return env, observations


def test_paper_bipedal_is_the_authors_network_on_bipedal_walker_observations():
    env, observations = bipedal_observations()
    torch.manual_seed(0)
    module = build_tp_module(PaperBipedalCatalog, env.observation_space, env.action_space)
    env.close()

    assert conv_shapes(module, torch.nn.Conv1d) == [
        (1, 32, (3,), (1,), (1,)),
        (32, 32, (3,), (1,), (1,)),
        (32, 64, (2,), (1,), (1,)),
        (64, 64, (1,), (1,), (0,)),
    ]
    assert [m.negative_slope for m in layers(module, torch.nn.LeakyReLU)] == [0.1] * 4
    assert layers(module, torch.nn.ReLU) == [] and layers(module, torch.nn.MaxPool1d) == []
    # The kernel-2 layer with padding 1 lengthens the 24 features to 25: 64 x 25 = 1600 into the LSTM.
    convs = module.encoder.encoder.tokenizer.net
    assert convs(torch.zeros(1, 1, 24)).shape == (1, 64 * 25)
    (lstm,) = layers(module, torch.nn.LSTM)
    assert (lstm.input_size, lstm.hidden_size) == (64 * 25, 128)
    conv_params = (3 * 1 * 32 + 32) + (3 * 32 * 32 + 32) + (2 * 32 * 64 + 64) + (1 * 64 * 64 + 64)
    lstm_params = 4 * 128 * (1600 + 128) + 2 * 4 * 128
    heads = (128 * 8 + 8) + (128 + 1) + (128 + 1)  # pi (4 means, 4 spreads), value, TP
    assert conv_params == 11_552 and lstm_params == 885_760
    assert num_parameters(module) == conv_params + lstm_params + heads == 898_602

    batch = torch.from_numpy(np.stack(observations)).reshape(2, 3, 24)
    out = module.forward_train({Columns.OBS: batch, Columns.STATE_IN: initial_state(module, 2)})
    assert out[Columns.ACTION_DIST_INPUTS].shape == (2, 3, 8)
    assert out["tp_predictions"].shape == (2, 3)
    assert module.compute_values({}, embeddings=out[Columns.EMBEDDINGS]).shape == (2, 3)
    # The policy is a separate choice: without `box_policy` it stays RLlib's diagonal Gaussian.
    dist_class = module.get_train_action_dist_cls()
    assert dist_class is TorchDiagGaussian
    assert dist_class.from_logits(out[Columns.ACTION_DIST_INPUTS]).sample().shape == (2, 3, 4)


def test_paper_bipedal_starts_from_the_authors_initialisation():
    space = gym.spaces.Box(-10.0, 10.0, (24,), np.float32)
    torch.manual_seed(0)
    module = build_tp_module(PaperBipedalCatalog, space, gym.spaces.Box(-1.0, 1.0, (4,), np.float32))
    gain = torch.nn.init.calculate_gain("leaky_relu")
    for conv in layers(module, torch.nn.Conv1d):
        fan_in = conv.in_channels * conv.kernel_size[0]
        fan_out = conv.out_channels * conv.kernel_size[0]
        bound = gain * (6.0 / (fan_in + fan_out)) ** 0.5
        assert conv.weight.abs().max() <= bound
        assert conv.weight.abs().max() > 0.9 * bound  # uniform over the whole Glorot range, not torch's narrower one
        assert torch.count_nonzero(conv.bias) == 0
    (lstm,) = layers(module, torch.nn.LSTM)
    assert torch.count_nonzero(lstm.bias_ih_l0) == 0 and torch.count_nonzero(lstm.bias_hh_l0) == 0
    head_norms = {"pi": 0.01, "vf": 1.0}
    for name, norm in head_norms.items():
        (linear,) = [m for m in getattr(module, name).modules() if isinstance(m, torch.nn.Linear)]
        torch.testing.assert_close(linear.weight.norm(dim=1), torch.full((linear.out_features,), norm))
        assert torch.count_nonzero(linear.bias) == 0
    torch.testing.assert_close(module.tp_head.weight.norm(dim=1), torch.ones(1))
    assert torch.count_nonzero(module.tp_head.bias) == 0


def test_the_other_presets_keep_pytorchs_default_initialisation():
    space = gym.spaces.Box(0.0, 1.0, (22, 8, 8), np.float32)
    torch.manual_seed(0)
    module = build_tp_module(PaperPommermanCatalog, space, gym.spaces.Discrete(6))
    assert all(torch.count_nonzero(conv.bias) > 0 for conv in layers(module, torch.nn.Conv2d))
    assert module.pi.net.mlp[0].weight.norm(dim=1).min() > 0.1  # not the authors' 0.01 rows


def test_paper_pommerman_layers_and_forward_on_feature_planes():
    space = gym.spaces.Box(0.0, 1.0, (22, 8, 8), np.float32)
    space.seed(0)
    torch.manual_seed(0)
    module = build_tp_module(PaperPommermanCatalog, space, gym.spaces.Discrete(6))

    assert not module.is_stateful()
    assert (
        conv_shapes(module, torch.nn.Conv2d)
        == [(22, 32, (3, 3), (1, 1), "same")] + [(32, 32, (3, 3), (1, 1), "same")] * 3
    )
    assert layers(module, torch.nn.MaxPool2d) == [] and layers(module, torch.nn.LSTM) == []
    convs = module.encoder.encoder.net[:8]
    assert convs(torch.zeros(1, 22, 8, 8)).shape == (1, 32, 8, 8)  # Padding 1 keeps the 8x8 board.
    (fc,) = layers(module, torch.nn.Linear)
    assert (fc.in_features, fc.out_features) == (32 * 8 * 8, 128)
    conv_params = (9 * 22 * 32 + 32) + 3 * (9 * 32 * 32 + 32)
    heads = (128 * 6 + 6) + (128 + 1) + (128 + 1)
    assert num_parameters(module) == conv_params + (2048 * 128 + 128) + heads == 297_416

    batch = torch.from_numpy(np.stack([space.sample() for _ in range(5)]))
    out = module.forward_train({Columns.OBS: batch})
    assert out[Columns.ACTION_DIST_INPUTS].shape == (5, 6)
    assert out[Columns.EMBEDDINGS].shape == (5, 128)
    assert out["tp_predictions"].shape == (5,)
    assert module.compute_values({}, embeddings=out[Columns.EMBEDDINGS]).shape == (5,)


@pytest.mark.parametrize(
    "catalog_class, shape",
    [
        (PaperPommermanCatalog, (22, 64)),
        (PaperAtariCatalog, (80,)),
        (PaperBipedalCatalog, (1, 80, 80)),
        (MinAtarCatalog, (10, 10)),
    ],
)
def test_preset_refuses_observations_of_the_wrong_rank(catalog_class, shape):
    with pytest.raises(ValueError, match="reads"):
        build_tp_module(catalog_class, gym.spaces.Box(0.0, 1.0, shape, np.float32), gym.spaces.Discrete(6))


def test_conv_trunk_config_checks_its_layers():
    with pytest.raises(ValueError, match="same length"):
        ConvTrunkConfig(input_dims=(1, 8, 8), conv_channels=(32, 32), kernel_sizes=(3,))
    with pytest.raises(ValueError, match="padding must be one of"):
        ConvTrunkConfig(input_dims=(1, 8, 8), conv_channels=(32,), kernel_sizes=(3,), padding="full")
    with pytest.raises(ValueError, match="one int >= 0 per layer"):
        ConvTrunkConfig(input_dims=(24,), conv_channels=(32, 32), kernel_sizes=(3, 3), padding=(1,))
    with pytest.raises(ValueError, match="too small"):  # Without padding, two 5x5 layers take 8 off each side.
        ConvTrunkConfig(input_dims=(1, 8, 8), conv_channels=(32, 32), kernel_sizes=(5, 5), padding="valid")


def test_conv_trunk_sizes_with_and_without_padding():
    same = ConvTrunkConfig(input_dims=(4, 10, 10), conv_channels=(16, 16), kernel_sizes=(3, 3), pool_size=2)
    valid = ConvTrunkConfig(input_dims=(4, 10, 10), conv_channels=(16, 16), kernel_sizes=(3, 3), padding="valid")
    assert same.spatial_dims == (2, 2) and same.flat_dim == 64  # 10 -> pool 5 -> pool 2
    assert valid.spatial_dims == (6, 6) and valid.output_dims == (16 * 36,)  # 10 -> 8 -> 6
    for config in (same, valid):
        assert config.build().net[:-1](torch.zeros(1, 4, 10, 10)).shape[1:] == (16, *config.spatial_dims)
    # Explicit paddings: k3 pad 1 keeps 24, k2 pad 1 adds one, k1 pad 0 keeps it.
    padded = ConvTrunkConfig(input_dims=(24,), conv_channels=(8, 8, 8), kernel_sizes=(3, 2, 1), padding=(1, 1, 0))
    assert padded.spatial_dims == (25,) and padded.flat_dim == 8 * 25
    assert padded.build().net[:-1](torch.zeros(1, 1, 24)).shape[1:] == (8, 25)
