"""`rl_tp/PaperBipedalWalker-v0`: the authors' observation rescaling and reward clipping, on known values."""

import gymnasium as gym
import numpy as np
import pytest

from rl_tp.envs.bipedal import ENV_RETURN_INFO_KEY, clip_and_rescale, clip_reward
from rl_tp.recording.episodes import reported_return


def test_observations_are_clipped_to_3_15_and_mapped_onto_10():
    raw = np.array([0.0, 1.0, -1.0, 3.15, -3.15, 5.0, -100.0, 0.315], dtype=np.float32)
    expected = np.array([0.0, 10 / 3.15, -10 / 3.15, 10.0, -10.0, 10.0, -10.0, 1.0], dtype=np.float32)
    np.testing.assert_allclose(clip_and_rescale(raw, 3.15, 10.0), expected, rtol=1e-6)
    np.testing.assert_allclose(clip_and_rescale(raw, 3.15, None), np.clip(raw, -3.15, 3.15))
    np.testing.assert_array_equal(clip_and_rescale(raw, None, None), raw)
    assert clip_and_rescale(raw, 3.15, 10.0).dtype == np.float32


def test_rewards_are_clipped_to_one():
    assert [clip_reward(r, 1.0) for r in (-100.0, -1.5, -0.3, 0.0, 0.25, 7.0)] == [-1.0, -1.0, -0.3, 0.0, 0.25, 1.0]
    assert clip_reward(-100.0, None) == -100.0


def test_the_env_trains_on_clipped_rewards_and_reports_its_own_return():
    env = gym.make("rl_tp/PaperBipedalWalker-v0")
    raw_env = gym.make("BipedalWalker-v3")
    assert env.observation_space == gym.spaces.Box(-10.0, 10.0, (24,), np.float32)
    obs, _ = env.reset(seed=5)
    raw_obs, _ = raw_env.reset(seed=5)
    np.testing.assert_allclose(obs, clip_and_rescale(raw_obs, 3.15, 10.0), rtol=1e-6)
    # Both legs pushed hard one way: the walker falls within a few hundred steps (the -100 penalty).
    action = np.array([1.0, 1.0, -1.0, -1.0], dtype=np.float32)
    rewards, raw_rewards = [], []
    for _ in range(1600):
        obs, reward, terminated, truncated, info = env.step(action)
        raw_obs, raw_reward, *_ = raw_env.step(action)
        rewards.append(reward)
        raw_rewards.append(raw_reward)
        assert np.all(np.abs(obs) <= 10.0)
        np.testing.assert_allclose(obs, clip_and_rescale(raw_obs, 3.15, 10.0), rtol=1e-5, atol=1e-6)
        if terminated or truncated:
            break
    assert terminated, "the walker was expected to fall"
    assert raw_rewards[-1] == -100.0 and rewards[-1] == -1.0
    assert max(abs(r) for r in rewards) <= 1.0
    np.testing.assert_allclose(rewards, np.clip(raw_rewards, -1, 1))
    assert info[ENV_RETURN_INFO_KEY] == pytest.approx(sum(raw_rewards))
    assert sum(rewards) > info[ENV_RETURN_INFO_KEY] + 90  # the fall cost 1, not 100
    # The recorder reports what the env wrote: both sides spell the key alike (the layering keeps two constants).
    assert reported_return(info, sum(rewards)) == pytest.approx(sum(raw_rewards))
    env.close()
    raw_env.close()


def test_transforms_switch_off_and_bad_options_are_refused():
    env = gym.make("rl_tp/PaperBipedalWalker-v0", observation_clip=None, observation_range=None, reward_clip=None)
    assert env.observation_space == gym.make("BipedalWalker-v3").observation_space
    env.close()
    with pytest.raises(ValueError, match="reward_clip must be a number > 0 or null"):
        gym.make("rl_tp/PaperBipedalWalker-v0", reward_clip=-1)
    with pytest.raises(ValueError, match="observation_range must be null when observation_clip is"):
        gym.make("rl_tp/PaperBipedalWalker-v0", observation_clip=None)
