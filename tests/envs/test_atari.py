"""`rl_tp/PaperAtari-v0`: the paper's Atari setting on real ALE games."""

import gymnasium as gym
import numpy as np
import pytest

from rl_tp.envs.atari import PAPER_ATARI_ENV_ID, PaperAtariEnv, register_atari_envs


@pytest.fixture(scope="module", autouse=True)
def registered():
    register_atari_envs()
    register_atari_envs()  # Idempotent.


def run_random_episode(env, seed, max_steps=3000):
    """Per-step (reward, terminated, truncated, lives, ALE frames consumed) of one random-action episode."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    ale = env.unwrapped.ale
    steps = []
    for _ in range(max_steps):
        frames_before = ale.getEpisodeFrameNumber()
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        steps.append((reward, terminated, truncated, info["lives"], ale.getEpisodeFrameNumber() - frames_before))
        if terminated or truncated:
            break
    return steps


def test_registered_env_observations_are_single_80x80_grayscale_frames():
    env = gym.make(PAPER_ATARI_ENV_ID, game="Pong")
    obs, _ = env.reset(seed=0)
    assert env.observation_space == gym.spaces.Box(0.0, 1.0, (1, 80, 80), np.float32)
    assert env.action_space == gym.spaces.Discrete(6)  # Minimal action set.
    assert obs.shape == (1, 80, 80) and obs.dtype == np.float32
    assert 0.0 <= obs.min() < obs.max() <= 1.0
    obs, *_ = env.step(0)
    assert obs in env.observation_space
    env.close()


def test_sticky_actions_and_frame_skip_of_two_to_four_frames():
    env = gym.make(PAPER_ATARI_ENV_ID, game="Pong", max_episode_steps=300)
    steps = run_random_episode(env, seed=1)
    assert env.unwrapped.ale.getFloat("repeat_action_probability") == pytest.approx(0.25)
    skips = [frames for *_, frames in steps]
    assert len(skips) == 300 and set(skips) == {2, 3, 4}
    assert 2.7 < np.mean(skips) < 3.3
    env.close()


def test_game_over_not_life_loss_ends_the_episode():
    env = gym.make(PAPER_ATARI_ENV_ID, game="Breakout")
    steps = run_random_episode(env, seed=2)
    lives = [life for _, _, _, life, _ in steps]
    assert lives[0] == 5 and lives[-1] == 0
    assert [terminated for _, terminated, *_ in steps].count(True) == 1 and steps[-1][1]
    assert env.unwrapped.ale.game_over()
    env.close()


def test_rewards_are_not_clipped():
    env = gym.make(PAPER_ATARI_ENV_ID, game="SpaceInvaders")
    rewards = [reward for reward, *_ in run_random_episode(env, seed=0)]
    assert max(rewards) >= 5.0  # Aliens score 5 to 30 points.
    env.close()


def test_seeding_reproduces_frames_and_frame_skips():
    def rollout(seed):
        env = PaperAtariEnv("Breakout")
        obs, _ = env.reset(seed=seed)
        frames, observations = [], [obs]
        for action in [1, 2, 3, 1, 2, 3] * 5:
            observations.append(env.step(action)[0])
            frames.append(env.ale.getEpisodeFrameNumber())
        env.close()
        return frames, np.stack(observations)

    frames, observations = rollout(7)
    same_frames, same_observations = rollout(7)
    other_frames, _ = rollout(8)
    assert frames == same_frames and np.array_equal(observations, same_observations)
    assert frames != other_frames


def test_frame_skip_range_is_checked():
    with pytest.raises(ValueError, match="frame_skip"):
        PaperAtariEnv("Pong", frame_skip=(3, 2))
