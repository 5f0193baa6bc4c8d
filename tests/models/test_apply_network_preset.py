"""`apply_network_preset` sets the preset's catalog on any actor-critic config and composes with TP in either order."""

import gymnasium as gym
import numpy as np
import pytest
from ray.rllib.algorithms.appo import APPOConfig
from ray.rllib.algorithms.impala import IMPALAConfig
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import DefaultPPOTorchRLModule
from ray.rllib.core.models.torch.encoder import TorchLSTMEncoder
from ray.rllib.core.rl_module.rl_module import RLModuleSpec

from rl_tp import with_terminal_prediction
from rl_tp.models import (
    NETWORK_PRESETS,
    MinAtarCatalog,
    PaperAtariCatalog,
    PaperBipedalCatalog,
    PaperPommermanCatalog,
    apply_network_preset,
)
from rl_tp.models.catalog import TorchConvTrunk
from rl_tp.tp.module import TerminalPredictionModuleMixin

SPACES = {
    "paper_atari": (gym.spaces.Box(0.0, 1.0, (1, 80, 80), np.float32), gym.spaces.Discrete(6), PaperAtariCatalog),
    "paper_bipedal": (
        gym.spaces.Box(-5.0, 5.0, (24,), np.float32),
        gym.spaces.Box(-1.0, 1.0, (4,), np.float32),
        PaperBipedalCatalog,
    ),
    "paper_pommerman": (
        gym.spaces.Box(0.0, 1.0, (22, 8, 8), np.float32),
        gym.spaces.Discrete(6),
        PaperPommermanCatalog,
    ),
    "minatar": (gym.spaces.Box(0.0, 1.0, (4, 10, 10), np.float32), gym.spaces.Discrete(3), MinAtarCatalog),
}
FEED_FORWARD = ("paper_pommerman", "minatar")


def base_config(config_class, preset):
    observation_space, action_space, _ = SPACES[preset]
    return config_class().environment(observation_space=observation_space, action_space=action_space)


def test_preset_names():
    assert NETWORK_PRESETS == ("default", "paper_atari", "paper_bipedal", "paper_pommerman", "minatar")


def test_unknown_preset_names_the_allowed_ones():
    with pytest.raises(ValueError, match="paper_atari.*paper_bipedal.*paper_pommerman.*minatar"):
        apply_network_preset(PPOConfig(), "paper_go")


def test_default_preset_returns_the_config_unchanged():
    config = PPOConfig()
    assert apply_network_preset(config, "default") is config


@pytest.mark.parametrize("preset", list(SPACES))
@pytest.mark.parametrize("tp_first", [False, True])
@pytest.mark.parametrize("config_class", [PPOConfig, IMPALAConfig, APPOConfig])
def test_preset_and_terminal_prediction_compose_in_either_order(config_class, tp_first, preset):
    config = base_config(config_class, preset)
    if tp_first:
        config = apply_network_preset(with_terminal_prediction(config), preset)
    else:
        config = with_terminal_prediction(apply_network_preset(config, preset))

    spec = config.get_rl_module_spec()
    assert spec.catalog_class is SPACES[preset][2]
    assert issubclass(spec.module_class, TerminalPredictionModuleMixin)
    assert spec.model_config["vf_share_layers"] is True and spec.model_config["head_fcnet_hiddens"] == []
    module = spec.build()
    assert module.catalog.latent_dims == (128,)
    assert module.tp_head.in_features == 128
    trunk = module.encoder.encoder
    if preset in FEED_FORWARD:
        assert isinstance(trunk, TorchConvTrunk)
    else:
        assert isinstance(trunk, TorchLSTMEncoder) and isinstance(trunk.tokenizer, TorchConvTrunk)


def test_preset_copies_the_config_and_keeps_user_settings():
    config = base_config(PPOConfig, "paper_pommerman").rl_module(model_config={"max_seq_len": 7})
    preset_config = apply_network_preset(config, "paper_pommerman")
    assert config._rl_module_spec is None and "vf_share_layers" not in config._model_config
    assert preset_config.get_rl_module_spec().model_config["max_seq_len"] == 7
    # A later model_config call does not undo the preset's shared trunk and linear heads.
    later = preset_config.copy(copy_frozen=False).rl_module(model_config={"max_seq_len": 9, "head_fcnet_hiddens": [64]})
    later_model_config = later.get_rl_module_spec().model_config
    assert later_model_config["max_seq_len"] == 9
    assert later_model_config["vf_share_layers"] is True and later_model_config["head_fcnet_hiddens"] == []
    # Without TP the module is the algorithm's own default one, on the paper's trunk.
    assert preset_config.get_rl_module_spec().module_class is DefaultPPOTorchRLModule


def test_preset_keeps_a_user_module_class():
    class MyModule(DefaultPPOTorchRLModule):
        pass

    config = base_config(PPOConfig, "paper_pommerman").rl_module(rl_module_spec=RLModuleSpec(module_class=MyModule))
    spec = with_terminal_prediction(apply_network_preset(config, "paper_pommerman")).get_rl_module_spec()
    assert issubclass(spec.module_class, MyModule) and issubclass(spec.module_class, TerminalPredictionModuleMixin)
    assert spec.catalog_class is PaperPommermanCatalog


@pytest.mark.parametrize(
    "module_settings",
    [
        {"model_config": {"vf_share_layers": False}},
        {"rl_module_spec": RLModuleSpec(model_config={"vf_share_layers": False})},
    ],
)
def test_preset_refuses_separate_trunks(module_settings):
    config = base_config(PPOConfig, "paper_pommerman").rl_module(**module_settings)
    with pytest.raises(ValueError, match="vf_share_layers=False"):
        apply_network_preset(config, "paper_pommerman")
