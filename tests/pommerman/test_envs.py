"""The gymnasium env, its registration, and the RLlib MultiAgentEnv."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from rl_tp.envs import POMMERMAN_ENV_ID, register_envs
from rl_tp.envs.pommerman import MiniPommermanEnv, observe
from rl_tp.envs.pommerman.features import NUM_PLANES, PLANE_NAMES
from tests.pommerman.pommerman_builders import make_state


@pytest.mark.parametrize("opponent", ["static", "random", "rule_based"])
def test_gymnasium_env_checker_passes(opponent):
    check_env(MiniPommermanEnv(opponent=opponent), skip_render_check=True)


def test_registration_is_idempotent_and_makes_the_env():
    register_envs()
    register_envs()
    env = gym.make(POMMERMAN_ENV_ID, opponent="static", start_corners="official")
    obs, info = env.reset(seed=0)
    assert obs.shape == (22, 8, 8) and obs.dtype == np.float32 and info["learner_id"] == 0
    assert env.action_space == gym.spaces.Discrete(6)


def test_seeded_episodes_are_reproducible():
    def episode(seed):
        env = MiniPommermanEnv(opponent="rule_based")
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in np.random.default_rng(0).integers(6, size=60).tolist():
            obs, r, term, trunc, _ = env.step(a)
            out.append(obs)
            if term or trunc:
                break
        return np.stack(out)

    assert np.array_equal(episode(3), episode(3))
    assert not np.array_equal(episode(3), episode(4))


def test_random_start_corners_vary_corner_and_learner_id():
    env = MiniPommermanEnv(opponent="static")
    corners, ids = set(), set()
    for seed in range(40):
        obs, info = env.reset(seed=seed)
        corners.add(tuple(np.argwhere(obs[8])[0]))
        ids.add(info["learner_id"])
    assert corners == {(1, 1), (1, 6), (6, 1), (6, 6)} and ids == {0, 1}
    env = MiniPommermanEnv(opponent="static", start_corners="official")
    for seed in range(5):
        obs, info = env.reset(seed=seed)
        assert info["learner_id"] == 0 and obs[8, 1, 1] == 1


def test_bad_arguments_raise_one_line_value_errors():
    with pytest.raises(ValueError, match="opponent must be one of"):
        MiniPommermanEnv(opponent="smart")
    with pytest.raises(ValueError, match="start_corners must be one of"):
        MiniPommermanEnv(start_corners="left")
    env = MiniPommermanEnv(opponent="static")
    env.reset(seed=0)
    for bad in (6, -1, 2.5, True):
        with pytest.raises(ValueError, match="action must be"):
            env.step(bad)


def test_rewards_and_termination_for_a_learner_that_blows_itself_up():
    env = MiniPommermanEnv(opponent="static", start_corners="official")
    env.reset(seed=0)
    total = 0.0
    for t in range(10):
        _, reward, terminated, truncated, info = env.step(5 if t == 0 else 0)  # bomb, then stand on it
        total += reward
    assert terminated and not truncated and total == -1.0 and info["winners"] == [1]


def test_truncated_at_the_800_step_limit():
    env = MiniPommermanEnv(opponent="static", start_corners="official")
    env.reset(seed=0)
    env.state.counts[0] = 799
    _, reward, terminated, truncated, _ = env.step(0)
    assert truncated and not terminated and reward == -1.0


def test_observation_planes_from_the_learners_view():
    rows = ["........", ".0o.....", "...*....", "..k.#+..", "........", "........", "......1.", "........"]
    s = make_state(
        rows,
        agents={1: {"ammo": 5, "blast_strength": 4, "can_kick": True}},
        bombs=[
            {"position": [1, 2], "life": 9, "blast_strength": 3, "moving_direction": 4},
            {"position": [6, 6], "life": 3, "bomber_id": 1},
        ],
        flames=[{"position": [2, 3], "life": 1}],
    )
    obs = observe(s, 0)
    assert obs.shape == (NUM_PLANES, 8, 8) and len(PLANE_NAMES) == 22
    assert obs.min() >= 0 and obs.max() <= 1
    p = {name: obs[i] for i, name in enumerate(PLANE_NAMES)}
    assert p["bomb"][1, 2] == 1 and p["bomb"][6, 6] == 1  # including the one under agent 1
    assert p["bomb_blast_strength"][1, 2] == pytest.approx(0.3)
    assert p["bomb_life"][6, 6] == pytest.approx(3 / 9) and p["bomb_moving_direction"][1, 2] == 1
    assert p["own_bombs"].sum() == 1 and p["own_bombs"][1, 2] == 1 and p["enemy_bombs"][6, 6] == 1
    assert p["flames"][2, 3] == 1 and p["flame_life"][2, 3] == pytest.approx(2 / 3)
    assert p["kick"][3, 2] == 1 and p["rigid"][3, 4] == 1 and p["wood"][3, 5] == 1
    assert p["own_position"][1, 1] == 1 and p["enemy_position"][6, 6] == 1
    assert (
        np.all(p["enemy_ammo"] == 0.5) and np.all(p["enemy_blast_strength"] == 0.4) and np.all(p["enemy_can_kick"] == 1)
    )
    assert np.all(p["own_ammo"] == 0.1) and np.all(p["own_can_kick"] == 0)
    flipped = observe(s, 1)
    assert flipped[8, 6, 6] == 1 and flipped[20, 6, 6] == 1 and flipped[21, 1, 2] == 1


def test_render_modes():
    env = MiniPommermanEnv(opponent="static", start_corners="official", render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    assert text.splitlines()[1][1] == "0" and "step 0" in text
    env = MiniPommermanEnv(opponent="static", render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (192, 192, 3) and img.dtype == np.uint8 and len(np.unique(img.reshape(-1, 3), axis=0)) > 3
    with pytest.raises(ValueError, match="render_mode"):
        MiniPommermanEnv(render_mode="human")


def test_gif_helper_writes_an_animation(tmp_path):
    from PIL import Image

    from rl_tp.envs.pommerman.record_gif import main

    out = tmp_path / "game.gif"
    main(["--out", str(out), "--seed", "1", "--player", "random"])
    with Image.open(out) as gif:
        assert gif.size == (192, 192) and gif.n_frames > 1


def test_multi_agent_env_passes_rllib_checks():
    from ray.rllib.utils.pre_checks.env import check_multiagent_environments

    from rl_tp.envs.pommerman import MiniPommermanMultiAgentEnv

    env = MiniPommermanMultiAgentEnv({"start_corners": "official"})
    check_multiagent_environments(env)
    obs, infos = env.reset(seed=1)
    assert set(obs) == {"agent_0", "agent_1"} and obs["agent_0"].shape == (22, 8, 8)
    assert env.observation_spaces["agent_1"].contains(obs["agent_1"])
    # agent_0 bombs and stays on it: it dies in step 10, agent_1 wins
    for t in range(10):
        obs, rewards, terms, truncs, infos = env.step({"agent_0": 5 if t == 0 else 0, "agent_1": 0})
    assert terms == {"agent_0": True, "agent_1": True, "__all__": True}
    assert truncs["__all__"] is False and rewards == {"agent_0": -1.0, "agent_1": 1.0}
    assert env.agents == []
    with pytest.raises(ValueError, match="start_corners"):
        MiniPommermanMultiAgentEnv({"start_corners": "x"})
    with pytest.raises(ValueError, match="config keys"):
        MiniPommermanMultiAgentEnv({"opponent": "static"})
