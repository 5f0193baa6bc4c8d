"""Small environments and builders shared by the TP tests.

`StepCounterEnv` shows the number of steps since reset in its observation, so a
test can check every TP target against the true step index. Its episode length
can depend on the EnvRunner, to test pooling over workers. The module is
registered for pickling by value so Ray workers can build it without the tests
being an installed package: pass the class itself to `config.environment(...)`.
"""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np
import ray.cloudpickle


class StepCounterEnv(gym.Env):
    """Observation `[t, 0, 0, 0]` at step t; episodes end after `length` steps.

    `env_config`: `length` (int), or `length_by_worker` ({worker_index: length}),
    and `truncate` (end by truncation instead of termination).
    """

    def __init__(self, env_config=None):
        env_config = env_config or {}
        by_worker = env_config.get("length_by_worker")
        worker_index = getattr(env_config, "worker_index", 0)
        self.length = int(by_worker[worker_index] if by_worker else env_config.get("length", 11))
        self.truncate = bool(env_config.get("truncate", False))
        self.observation_space = gym.spaces.Box(0.0, 10_000.0, (4,), np.float32)
        self.action_space = gym.spaces.Discrete(2)
        self.t = 0

    def _obs(self):
        return np.array([self.t, 0.0, 0.0, 0.0], np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        self.t += 1
        done = self.t >= self.length
        return self._obs(), float(action), done and not self.truncate, done and self.truncate, {}


ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
