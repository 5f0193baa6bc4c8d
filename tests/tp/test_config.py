"""`with_terminal_prediction` wires TP in and keeps what the user already set."""

import pytest
from ray import tune
from ray.rllib.algorithms.appo import APPOConfig
from ray.rllib.algorithms.impala import IMPALAConfig
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.algorithms.sac import SACConfig
from ray.rllib.callbacks.callbacks import RLlibCallback
from ray.rllib.connectors.learner import AddInfosFromEpisodesToTrainBatch

from rl_tp import with_terminal_prediction
from rl_tp.tp.callbacks import TerminalPredictionCallback
from rl_tp.tp.learner import TerminalPredictionLearnerMixin, TPAPPOTorchLearner, TPIMPALATorchLearner, TPPPOTorchLearner
from rl_tp.tp.module import TPAPPOTorchRLModule, TPPPOTorchRLModule
from rl_tp.tp.targets import AddTerminalPredictionTargets


class UserCallback(RLlibCallback):
    pass


@pytest.mark.parametrize(
    "config_class, learner_class, module_class",
    [
        (PPOConfig, TPPPOTorchLearner, TPPPOTorchRLModule),
        (IMPALAConfig, TPIMPALATorchLearner, TPPPOTorchRLModule),
        (APPOConfig, TPAPPOTorchLearner, TPAPPOTorchRLModule),
    ],
)
def test_wires_learner_module_callback_and_options(config_class, learner_class, module_class):
    config = with_terminal_prediction(config_class().environment("CartPole-v1"))
    assert config.learner_class is learner_class
    assert config.get_rl_module_spec().module_class is module_class
    assert config.model_config["vf_share_layers"] is True
    assert TerminalPredictionCallback in config.callbacks_class
    assert config.learner_config_dict == {
        "tp_coeff": 0.5,
        "tp_clip": True,
        "tp_estimator": "mean",
        "tp_window": 100,
        "tp_ema_decay": 0.99,
        "tp_head": "sigmoid",
    }
    assert config.model_config["tp_head"] == "sigmoid"  # the module, not the learner, applies the head
    pieces = config.build_learner_connector(None, None).connectors
    assert sum(isinstance(p, AddTerminalPredictionTargets) for p in pieces) == 1


def test_keeps_user_settings_and_does_not_modify_the_input():
    original = (
        PPOConfig()
        .environment("CartPole-v1")
        .rl_module(model_config={"fcnet_hiddens": [17]})
        .callbacks(UserCallback)
        .learners(
            learner_connector=lambda obs, act: AddInfosFromEpisodesToTrainBatch(), learner_config_dict={"mine": 1}
        )
    )
    config = with_terminal_prediction(original, tp_coeff=0.25, estimator="ema", ema_decay=0.9, clip=False)
    assert config.model_config["fcnet_hiddens"] == [17]
    assert config.callbacks_class == [UserCallback, TerminalPredictionCallback]
    assert config.learner_config_dict["mine"] == 1 and config.learner_config_dict["tp_coeff"] == 0.25
    assert config.learner_config_dict["tp_estimator"] == "ema" and config.learner_config_dict["tp_clip"] is False
    kinds = [type(p) for p in config.build_learner_connector(None, None).connectors]
    assert kinds.index(AddInfosFromEpisodesToTrainBatch) < kinds.index(AddTerminalPredictionTargets)
    # The input config is untouched.
    assert original.learner_class is not config.learner_class
    assert "tp_coeff" not in original.learner_config_dict
    # Applying it twice does not stack a second TP piece or callback.
    twice = with_terminal_prediction(config)
    assert twice.callbacks_class.count(TerminalPredictionCallback) == 1
    assert [type(p) for p in twice.build_learner_connector(None, None).connectors].count(
        AddTerminalPredictionTargets
    ) == 1


def test_user_learner_class_is_extended():
    class MyLearner(TPPPOTorchLearner.__mro__[2]):  # PPOTorchLearner
        pass

    config = with_terminal_prediction(PPOConfig().learners(learner_class=MyLearner))
    assert issubclass(config.learner_class, MyLearner)
    assert issubclass(config.learner_class, TerminalPredictionLearnerMixin)


@pytest.mark.parametrize("bad", [-0.1, "0.5", None, True, {"grid_search": []}, {"grid_search": [0.5, -1]}])
def test_bad_coeff_is_refused(bad):
    with pytest.raises(ValueError, match="tp_coeff"):
        with_terminal_prediction(PPOConfig(), tp_coeff=bad)


def test_head_option_reaches_the_module_and_a_bad_one_is_refused():
    config = with_terminal_prediction(PPOConfig(), head="linear", clip=False)
    assert config.model_config["tp_head"] == "linear" and config.learner_config_dict["tp_clip"] is False
    with pytest.raises(ValueError, match=r"tp_head.*sigmoid.*linear"):
        with_terminal_prediction(PPOConfig(), head="tanh")


def test_grid_search_coeff_is_accepted():
    config = with_terminal_prediction(PPOConfig(), tp_coeff=tune.grid_search([0.0, 0.5]))
    assert config.learner_config_dict["tp_coeff"] == {"grid_search": [0.0, 0.5]}


def test_separate_trunk_and_unsupported_algorithms_are_refused():
    with pytest.raises(ValueError, match="vf_share_layers=False"):
        with_terminal_prediction(PPOConfig().rl_module(model_config={"vf_share_layers": False}))
    with pytest.raises(ValueError, match="supports"):
        with_terminal_prediction(SACConfig())
