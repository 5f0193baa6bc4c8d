"""`ClockEnv`: the observation's first feature is t / length, episodes last exactly `length` steps."""

import gymnasium as gym
import numpy as np
import pytest

import rl_tp  # noqa: F401  (registers rl_tp/Clock-v0)
from rl_tp.envs import CLOCK_ENV_ID
from rl_tp.envs.clock import ClockEnv


def test_the_first_feature_is_the_clock_and_episodes_have_the_fixed_length():
    env = gym.make(CLOCK_ENV_ID, length=7, noise_features=3)
    for episode in range(2):
        observation, _ = env.reset(seed=episode)
        assert observation.shape == (4,) and observation.dtype == np.float32
        clock, rewards = [observation[0]], []
        for t in range(7):
            observation, reward, terminated, truncated, _ = env.step(t % 2 if t < 4 else 1 - t % 2)
            clock.append(observation[0])
            rewards.append(reward)
            assert terminated == (t == 6) and not truncated
        np.testing.assert_allclose(clock, np.arange(8) / 7, rtol=1e-6)
        assert rewards == [1.0] * 4 + [0.0] * 3  # reward 1 exactly when action == t % 2


def test_the_noise_differs_between_steps_and_seeds():
    env = ClockEnv(noise_features=2)
    first, _ = env.reset(seed=0)
    second, *_ = env.step(0)
    again, _ = env.reset(seed=1)
    assert not np.allclose(first[1:], second[1:]) and not np.allclose(first[1:], again[1:])


def test_box_actions_are_rewarded_by_the_first_torques_sign():
    env = ClockEnv(actions="box", noise_features=23)
    observation, _ = env.reset(seed=0)
    assert observation.shape == (24,) and env.action_space.shape == (4,)
    rewards = [env.step(np.array([sign, 0.0, 0.0, 0.0], np.float32))[1] for sign in (-0.5, 0.5, 0.5, -0.5)]
    assert rewards == [1.0, 1.0, 0.0, 0.0]  # t = 0, 1, 2, 3: positive on odd steps


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        ({"length": 0}, "ClockEnv needs length >= 1 and noise_features >= 0"),
        ({"noise_features": -1}, "ClockEnv needs length >= 1 and noise_features >= 0"),
        ({"actions": "multi"}, r"ClockEnv's actions must be one of \('discrete', 'box'\), got 'multi'"),
    ],
)
def test_a_bad_setting_is_refused_in_one_line(bad, message):
    with pytest.raises(ValueError, match=message):
        ClockEnv(**bad)
