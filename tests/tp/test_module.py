"""The TP head on RLlib's MLP, CNN and LSTM encoders, and its absence from inference-only copies."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.rl_module import RLModuleSpec

from rl_tp.tp.columns import TP_PREDICTIONS
from rl_tp.tp.module import TPAPPOTorchRLModule, TPPPOTorchRLModule, with_tp_head

ACTIONS = gym.spaces.Discrete(3)
CASES = {
    "mlp": (gym.spaces.Box(-1, 1, (6,), np.float32), {"fcnet_hiddens": [32, 16]}, 16),
    "cnn": (
        gym.spaces.Box(0, 1, (16, 16, 3), np.float32),
        {"conv_filters": [[8, [4, 4], 2], [16, [4, 4], 2]], "conv_activation": "relu"},
        None,
    ),
    "lstm": (gym.spaces.Box(-1, 1, (6,), np.float32), {"use_lstm": True, "lstm_cell_size": 24, "max_seq_len": 5}, 24),
}


def _module(module_class, case, inference_only=False):
    obs_space, model_config, _ = CASES[case]
    spec = RLModuleSpec(
        module_class=module_class,
        observation_space=obs_space,
        action_space=ACTIONS,
        model_config={"vf_share_layers": True, **model_config},
        inference_only=inference_only,
    )
    return spec.build()


@pytest.mark.parametrize("module_class", [TPPPOTorchRLModule, TPAPPOTorchRLModule], ids=["ppo", "appo"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_forward_train_predicts_closeness_per_step(module_class, case):
    module = _module(module_class, case)
    obs_space, _, latent = CASES[case]
    if latent is not None:
        assert module.tp_head.in_features == latent
    assert module.tp_head.out_features == 1
    batch_size, time = 4, 5
    if case == "lstm":
        obs = torch.rand((batch_size, time) + obs_space.shape)
        state = {k: torch.zeros((batch_size,) + tuple(v.shape)) for k, v in module.get_initial_state().items()}
        batch = {Columns.OBS: obs, Columns.STATE_IN: state}
        expected = (batch_size, time)
    else:
        batch = {Columns.OBS: torch.rand((batch_size,) + obs_space.shape)}
        expected = (batch_size,)
    out = module.forward_train(batch)
    prediction = out[TP_PREDICTIONS]
    assert tuple(prediction.shape) == expected
    assert torch.all((prediction > 0) & (prediction < 1))
    # Inference forward is unchanged: no TP output there.
    assert TP_PREDICTIONS not in module.forward_inference(batch)


def test_inference_only_copy_has_no_tp_head():
    module = _module(TPPPOTorchRLModule, "mlp", inference_only=True)
    assert not hasattr(module, "tp_head")
    assert "tp_head" in TPPPOTorchRLModule.get_non_inference_attributes(_module(TPPPOTorchRLModule, "mlp"))


def test_separate_trunks_are_refused():
    spec = RLModuleSpec(
        module_class=TPPPOTorchRLModule,
        observation_space=CASES["mlp"][0],
        action_space=ACTIONS,
        model_config={"vf_share_layers": False},
    )
    with pytest.raises(ValueError, match="vf_share_layers"):
        spec.build()


def test_with_tp_head_refuses_non_actor_critic_modules():
    from ray.rllib.core.rl_module.torch import TorchRLModule

    with pytest.raises(ValueError, match="DefaultPPOTorchRLModule"):
        with_tp_head(TorchRLModule)
    assert with_tp_head(TPPPOTorchRLModule) is TPPPOTorchRLModule


def test_linear_head_is_the_same_layer_without_the_sigmoid():
    """`tp_head: linear` (the authors' continuous code) returns the layer's output itself, unbounded."""
    obs_space, model_config, _ = CASES["mlp"]
    modules = {}
    for head in ("sigmoid", "linear"):
        torch.manual_seed(0)
        modules[head] = RLModuleSpec(
            module_class=TPPPOTorchRLModule,
            observation_space=obs_space,
            action_space=ACTIONS,
            model_config={"vf_share_layers": True, **model_config, "tp_head": head},
        ).build()
    with torch.no_grad():
        modules["linear"].tp_head.bias.fill_(3.0)
        modules["sigmoid"].tp_head.bias.fill_(3.0)
    batch = {Columns.OBS: torch.rand((8,) + obs_space.shape)}
    linear = modules["linear"].forward_train(batch)[TP_PREDICTIONS]
    sigmoid = modules["sigmoid"].forward_train(batch)[TP_PREDICTIONS]
    torch.testing.assert_close(torch.sigmoid(linear), sigmoid)
    assert linear.min() > 1  # a bias of 3 puts the linear output above the sigmoid's range


def test_unknown_head_is_refused():
    obs_space, model_config, _ = CASES["mlp"]
    spec = RLModuleSpec(
        module_class=TPPPOTorchRLModule,
        observation_space=obs_space,
        action_space=ACTIONS,
        model_config={"vf_share_layers": True, **model_config, "tp_head": "relu"},
    )
    with pytest.raises(ValueError, match=r"tp_head.*sigmoid.*linear"):
        spec.build()
