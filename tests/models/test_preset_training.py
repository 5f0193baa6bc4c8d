"""The paper presets train inside RLlib's real pipeline (PPO + Terminal Prediction, two tiny iterations each).

Two, because TP's targets need the mean episode length N, which the tracker
first reports after the first iteration: before that every target is masked.
"""

import gymnasium as gym
import numpy as np
import pytest
from ray.rllib.algorithms.ppo import PPOConfig

from rl_tp import with_terminal_prediction
from rl_tp.envs.atari import PAPER_ATARI_ENV_ID, register_atari_envs
from rl_tp.models import apply_network_preset

pytestmark = pytest.mark.usefixtures("ray_session")


class FeaturePlanesEnv(gym.Env):
    """Random 22x8x8 feature planes; episodes end after 6 to 12 steps (so TP has targets)."""

    def __init__(self, env_config=None):
        self.observation_space = gym.spaces.Box(0.0, 1.0, (22, 8, 8), np.float32)
        self.action_space = gym.spaces.Discrete(6)
        self.length = self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.length = 0, int(self.np_random.integers(6, 13))
        return self._obs(), {}

    def step(self, action):
        self.t += 1
        return self._obs(), float(action == 0), self.t >= self.length, False, {}

    def _obs(self):
        return (self.np_random.random((22, 8, 8)) < 0.1).astype(np.float32)


def train_two_iterations(config):
    algo = config.build_algo()
    try:
        algo.train()
        return algo.train(), algo.get_module()
    finally:
        algo.stop()


def tiny_ppo(env, env_config, batch_size):
    # One minibatch per iteration: with LSTMs, RLlib's PPO can cut a tiny batch of
    # zero-padded sequences into a minibatch with nothing to learn from (NaN losses).
    return (
        PPOConfig()
        .environment(env, env_config=env_config)
        .env_runners(num_env_runners=0, rollout_fragment_length=batch_size)
        .training(train_batch_size=batch_size, minibatch_size=batch_size, num_epochs=1)
    )


def assert_tp_trained(result):
    stats = result["learners"]["default_policy"]
    assert stats["tp_valid_fraction"] > 0  # The tracker knew N, so steps had TP targets.
    assert np.isfinite(stats["tp_loss"]) and stats["tp_loss"] > 0
    assert np.isfinite(stats["total_loss"])


def test_paper_pommerman_preset_trains_with_terminal_prediction():
    config = apply_network_preset(with_terminal_prediction(tiny_ppo(FeaturePlanesEnv, {}, 64)), "paper_pommerman")
    result, module = train_two_iterations(config)
    assert module.encoder.encoder.net[9].out_features == 128  # The paper's FC(128) trained.
    assert_tp_trained(result)


def test_paper_atari_preset_trains_its_lstm_on_pong():
    register_atari_envs()
    ppo = tiny_ppo(PAPER_ATARI_ENV_ID, {"game": "Pong", "max_episode_steps": 30}, 40)
    config = with_terminal_prediction(
        apply_network_preset(ppo.rl_module(model_config={"max_seq_len": 20}), "paper_atari")
    )
    result, module = train_two_iterations(config)
    assert module.is_stateful() and module.encoder.encoder.lstm.hidden_size == 128
    assert_tp_trained(result)
