"""`rl_tp/MinAtar-v0` and the `minatar` preset: MinAtar's real games, MinAtar's network, one real A3C-TP run."""

import importlib.util
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch
from ray.rllib.core.columns import Columns

from rl_tp import register_envs, with_terminal_prediction
from rl_tp._extras import MissingExtra
from rl_tp.algorithms import A3CConfig
from rl_tp.envs.minatar import MINATAR_ENV_ID, MINATAR_GAMES, MinAtarEnv
from rl_tp.models import MinAtarCatalog, apply_network_preset
from rl_tp.models.catalog import TorchConvTrunk
from tests.waiting import metric, train_until

# Per game: (channels, minimal action set size), from MinAtar 1.0.15.
GAMES = {"breakout": (4, 3), "asterix": (4, 5), "freeway": (7, 3), "seaquest": (10, 6), "space_invaders": (6, 4)}


def rollout(env, seed, steps=300):
    """Observations, rewards and episode ends of `steps` random-action steps from `reset(seed=seed)`."""
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    observations, rewards, ends = [obs], [], []
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        rewards.append(reward)
        ends.append(terminated or truncated)
        if terminated or truncated:
            obs, _ = env.reset()
        observations.append(obs)
    return np.stack(observations), np.array(rewards), np.array(ends)


@pytest.mark.parametrize("game", MINATAR_GAMES)
def test_registered_env_gives_channels_first_float_planes(game):
    register_envs()
    register_envs()  # Idempotent.
    channels, num_actions = GAMES[game]
    env = gym.make(MINATAR_ENV_ID, game=game)
    assert env.observation_space == gym.spaces.Box(0.0, 1.0, (channels, 10, 10), np.float32)
    assert env.action_space == gym.spaces.Discrete(num_actions)
    observations, rewards, _ = rollout(env, seed=0, steps=50)
    assert observations.dtype == np.float32 and observations.shape[1:] == (channels, 10, 10)
    assert set(np.unique(observations)) <= {0.0, 1.0} and observations.max() == 1.0
    assert all(obs in env.observation_space for obs in observations)
    # Channels first: the planes are MinAtar's (10, 10, C) state, transposed.
    np.testing.assert_array_equal(observations[-1], env.unwrapped.minatar.state().transpose(2, 0, 1))
    assert all(isinstance(reward, float) for reward in rewards.tolist())
    env.close()


def test_full_action_set_has_minatars_six_actions():
    assert MinAtarEnv("breakout", use_minimal_action_set=False).action_space == gym.spaces.Discrete(6)


def test_same_seed_same_episodes_other_seed_others():
    env = MinAtarEnv("breakout")  # Sticky actions (0.1) and difficulty ramping on, as by default.
    assert env.minatar.sticky_action_prob == pytest.approx(0.1)
    first = rollout(env, seed=5)
    again = rollout(env, seed=5)  # The same env instance, reseeded after a run.
    fresh = rollout(MinAtarEnv("breakout"), seed=5)
    other = rollout(MinAtarEnv("breakout"), seed=6)
    assert first[2].sum() >= 3  # Several episodes, so resets without a seed are covered too.
    for a, b in ((first, again), (first, fresh)):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)
    assert not np.array_equal(first[0], other[0])


def test_sticky_actions_repeat_noop_from_every_reset():
    """With probability 1 every step repeats the previous action, which a reset makes NOOP: the paddle never moves."""
    env = MinAtarEnv("breakout", sticky_action_prob=1.0)
    for seed in (0, 1):
        observations, _, _ = rollout(env, seed=seed, steps=40)
        paddle = observations[:, 0]
        assert (paddle == paddle[0]).all()


def test_unknown_game_names_the_allowed_ones():
    with pytest.raises(ValueError, match="pong.*breakout, asterix, freeway, seaquest, space_invaders"):
        MinAtarEnv("pong")


def test_without_the_extra_making_the_env_names_it(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "minatar" else real(name, *a))
    monkeypatch.delitem(sys.modules, "rl_tp.envs.minatar")  # Imported again by the entry point; restored after.
    with pytest.raises(MissingExtra, match="'minatar' extra.*pip install 'rl-tp\\[minatar\\]'"):
        gym.make(MINATAR_ENV_ID, game="breakout")


def test_max_episode_steps_truncates():
    env = MinAtarEnv("freeway", max_episode_steps=5)  # Freeway ends only after 2,500 steps.
    env.reset(seed=0)
    ends = [env.step(0)[2:4] for _ in range(5)]
    assert ends == [(False, False)] * 4 + [(False, True)]
    env.reset()
    assert env.step(0)[2:4] == (False, False)  # The count starts again at a reset.
    # Through gymnasium (and RLlib's env_config) the name goes to gymnasium's TimeLimit, which truncates the same.
    wrapped = gym.make(MINATAR_ENV_ID, game="freeway", max_episode_steps=5)
    wrapped.reset(seed=0)
    assert [wrapped.step(0)[3] for _ in range(5)] == [False] * 4 + [True]
    with pytest.raises(ValueError, match="max_episode_steps"):
        MinAtarEnv("freeway", max_episode_steps=0)


def minatar_a3c_config(**environment):
    """A3C-TP with the `minatar` preset; `environment`: the arguments of `A3CConfig.environment`."""
    return with_terminal_prediction(apply_network_preset(A3CConfig().environment(**environment), "minatar"))


def test_minatar_preset_is_minatars_network_and_gives_logits():
    env = MinAtarEnv("breakout")
    spec = minatar_a3c_config(
        observation_space=env.observation_space, action_space=env.action_space
    ).get_rl_module_spec()
    assert spec.catalog_class is MinAtarCatalog
    torch.manual_seed(0)
    module = spec.build()
    trunk = module.encoder.encoder
    assert isinstance(trunk, TorchConvTrunk) and not module.is_stateful()
    convs = [m for m in trunk.modules() if isinstance(m, torch.nn.Conv2d)]
    assert [(c.in_channels, c.out_channels, c.kernel_size, c.stride, c.padding) for c in convs] == [
        (4, 16, (3, 3), (1, 1), "valid")
    ]
    assert trunk.net[:2](torch.zeros(1, 4, 10, 10)).shape == (1, 16, 8, 8)  # No padding: 10x10 -> 8x8.
    (fc,) = [m for m in trunk.modules() if isinstance(m, torch.nn.Linear)]
    assert (fc.in_features, fc.out_features) == (16 * 8 * 8, 128)
    heads = (128 * 3 + 3) + (128 + 1) + (128 + 1)  # pi, value, TP
    assert sum(p.numel() for p in module.parameters()) == (9 * 4 * 16 + 16) + (1024 * 128 + 128) + heads == 132_437

    observations, _, _ = rollout(env, seed=0, steps=7)
    out = module.forward_train({Columns.OBS: torch.from_numpy(observations)})
    assert out[Columns.ACTION_DIST_INPUTS].shape == (8, 3)
    assert out["tp_predictions"].shape == (8,)
    assert module.compute_values({}, embeddings=out[Columns.EMBEDDINGS]).shape == (8,)


def test_a3c_tp_trains_on_minatar_breakout(ray_session):
    config = (
        minatar_a3c_config(env=MINATAR_ENV_ID, env_config={"game": "breakout"})
        .env_runners(num_env_runners=1)
        .training(t_max=20)
        .reporting(min_time_s_per_iteration=1)
        .debugging(seed=0)
    )
    algo = config.build_algo()
    try:
        # Breakout's random episodes last about 10 steps: TP's N is known after the first ones.
        results = train_until(
            algo, lambda results: metric(results[-1], "learners/default_policy/tp_valid_fraction", 0) > 0
        )
    finally:
        algo.stop()
    stats = results[-1]["learners"]["default_policy"]
    assert stats["tp_valid_fraction"] > 0 and np.isfinite(stats["tp_loss"])
    assert 0 < stats["tp_episode_len_mean"] < 100
    assert np.isfinite(results[-1]["env_runners"]["episode_return_mean"])
