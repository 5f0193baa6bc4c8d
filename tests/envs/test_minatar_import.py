"""`rl_tp.envs.minatar` plays MinAtar's games without importing the `minatar` package (and its matplotlib and seaborn).

`MinAtarGame` re-states `minatar.Environment`; these tests hold it to MinAtar's own wrapper step for step, and
check that a process that makes, steps and unpickles the env never imports the plotting libraries.
"""

import json
import pickle
import subprocess
import sys

import numpy as np
import pytest

from rl_tp.envs.minatar import MINATAR_GAMES, MinAtarEnv, MinAtarGame
from tests.timescale import scaled

HEAVY = ("matplotlib", "seaborn")


@pytest.mark.parametrize("game", MINATAR_GAMES)
@pytest.mark.parametrize(("sticky", "ramping"), [(0.1, True), (0.5, False)])
def test_game_steps_as_minatar_environment_does(game, sticky, ramping):
    import minatar  # Imported here only: the reference the re-stated wrapper is held to.

    ours = MinAtarGame(game, sticky, ramping)
    reference = minatar.Environment(game, sticky_action_prob=sticky, difficulty_ramping=ramping)
    assert ours.env.minimal_action_set() == reference.minimal_action_set()
    assert ours.env.state_shape() == reference.state_shape()
    for wrapper in (ours, reference):
        wrapper.seed(3)
        wrapper.reset()
    actions = np.random.default_rng(0).integers(0, 6, size=2000)
    episodes = 0
    for action in actions:
        reward, terminal = ours.act(int(action))
        assert (reward, terminal) == reference.act(int(action))
        assert ours.last_action == reference.last_action
        np.testing.assert_array_equal(ours.state(), reference.state())
        if terminal:
            episodes += 1
            ours.reset()  # Unseeded resets go on drawing from the one seeded RNG.
            reference.reset()
    assert episodes >= 2 or game == "freeway"  # Resets are covered; Freeway's episodes last 2,500 steps.


def test_making_stepping_and_unpickling_the_env_imports_no_plotting_library(tmp_path):
    env = MinAtarEnv("breakout")
    env.reset(seed=4)
    for _ in range(5):
        env.step(1)
    pickled = tmp_path / "env.pkl"
    pickled.write_bytes(pickle.dumps(env))
    expected = [env.step(action)[0].tolist() for action in (0, 1, 2)]
    script = f"""
import json, pickle, sys
import gymnasium as gym
from rl_tp import register_envs
register_envs()
for game in {MINATAR_GAMES!r}:
    env = gym.make("rl_tp/MinAtar-v0", game=game)
    env.reset(seed=0)
    for _ in range(20):
        env.step(env.action_space.sample())
restored = pickle.loads(open({str(pickled)!r}, "rb").read())
steps = [restored.step(action)[0].tolist() for action in (0, 1, 2)]
print(json.dumps({{"steps": steps, "loaded": [m for m in {HEAVY!r} if m in sys.modules]}}))
"""
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=scaled(300)
    )
    out = json.loads(result.stdout.splitlines()[-1])
    assert out["loaded"] == []
    assert out["steps"] == expected  # The unpickled env goes on exactly as the original.
