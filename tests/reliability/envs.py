"""Test-only environments for the fault tests.

`FailingEnv` is CartPole that raises `RuntimeError` at a chosen step, once per
study: before raising it creates the marker file named in its env_config, and
an env that finds the marker never raises. So a trial fails once and its
retry (Tune restarts it from its last checkpoint) runs clean.

`NeverEndingEnv` never terminates or truncates.

The gymnasium id `tests.reliability.envs:RlTpTestFailing-v0` works in every
process that can import `tests` (repo root on PYTHONPATH): gymnasium imports
the module named before the colon, which registers the id. The runner checks
ids against gymnasium's registry in the driver, so importing this module also
registers the full `module:id` spelling there (see `tests/reliability/launch.py`).
"""

from __future__ import annotations

import os
import sys

import gymnasium as gym
import numpy as np
import ray.cloudpickle
from gymnasium.envs.classic_control.cartpole import CartPoleEnv

FAILING_ID = "RlTpTestFailing-v0"
FAILING_MODULE_ID = f"{__name__}:{FAILING_ID}"


class FailingEnv(CartPoleEnv):
    """CartPole whose `fail_at_step`-th step (counted per env instance) raises, unless `marker` exists."""

    def __init__(self, fail_at_step: int = 100, marker: str = "", **kwargs):
        super().__init__(**kwargs)
        self.fail_at_step = int(fail_at_step)
        self.marker = marker
        self.steps = 0

    def step(self, action):
        self.steps += 1
        if self.steps == self.fail_at_step and self.marker and not os.path.exists(self.marker):
            with open(self.marker, "w") as handle:
                handle.write(f"{os.getpid()}\n")
            raise RuntimeError(f"FailingEnv: injected failure at step {self.steps}")
        return super().step(action)


class NeverEndingEnv(gym.Env):
    """Four zeros in, reward 1 per step, and no episode ever ends."""

    def __init__(self, env_config=None):
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(4, np.float32), {}

    def step(self, action):
        return np.zeros(4, np.float32), 1.0, False, False, {}


def register() -> None:
    for env_id in (FAILING_ID, FAILING_MODULE_ID):
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=f"{__name__}:FailingEnv", max_episode_steps=500)


register()
ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
