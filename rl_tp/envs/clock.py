"""`ClockEnv`: an environment whose observation carries the TP target, to check TP's wiring end to end.

Every episode lasts exactly `length` steps (100 by default) and the first observation
feature is `t / length`, t the steps since reset; the other `noise_features` are standard
normal noise (23 of them give BipedalWalker's 24 features, for the `paper_bipedal` network).
Once the running mean episode length N equals `length`, the TP target i/N *is* the first
feature, so a TP head that cannot learn it on this env points at the wiring (targets
and predictions not meeting, a head that sees no gradient) or at a trunk that loses its input,
not at a hard fit. `actions="discrete"` (the default): two actions, reward 1 when
`action == t % 2`; `actions="box"`: BipedalWalker's four torques in [-1, 1], reward 1 when the
first one's sign says the same (positive on odd steps). The policy and value have something to
learn beside the clock.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

DEFAULT_LENGTH = 100
ACTION_KINDS = ("discrete", "box")


class ClockEnv(gym.Env):
    """Observation `[t / length, noise...]`; episodes end (terminated) after exactly `length` steps."""

    def __init__(self, length: int = DEFAULT_LENGTH, noise_features: int = 2, actions: str = "discrete") -> None:
        self.length, self.actions = int(length), actions
        if self.length < 1 or noise_features < 0:
            raise ValueError(f"ClockEnv needs length >= 1 and noise_features >= 0, got {length} and {noise_features}")
        if self.actions not in ACTION_KINDS:
            raise ValueError(f"ClockEnv's actions must be one of {ACTION_KINDS}, got {self.actions!r}")
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (1 + noise_features,), np.float32)
        self.action_space = (
            gym.spaces.Discrete(2) if self.actions == "discrete" else gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
        )
        self.t = 0

    def _observation(self) -> np.ndarray:
        noise = self.np_random.standard_normal(self.observation_space.shape[0] - 1)
        return np.concatenate([[self.t / self.length], noise]).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.t = 0
        return self._observation(), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        chosen = int(action) if self.actions == "discrete" else int(np.asarray(action)[0] > 0)
        reward = float(chosen == self.t % 2)
        self.t += 1
        return self._observation(), reward, self.t >= self.length, False, {}
