"""The A3C-TP authors' BipedalWalker setting as one gymnasium env: `rl_tp/PaperBipedalWalker-v0`.

Gymnasium's `BipedalWalker-v3` (its own end: the walker falls, reaches the end, or
is truncated at 1,600 steps) with the two transforms of the authors' continuous
A3C-TP code, each an option (None switches it off):

- `observation_clip` (3.15) and `observation_range` (10.0): every observation
  feature is clipped to [-3.15, 3.15] and rescaled linearly onto [-10, 10]
  (`x * 10 / 3.15`): the lidar and joint features, most of which lie in [-1, 1],
  reach the network at a scale of several units, and the rare large velocities
  are cut off.
- `reward_clip` (1.0): each step's reward is clipped to [-1, 1] for training, so
  the fall penalty of -100 becomes -1: a fall costs about as much as a few steps'
  progress instead of dwarfing the whole episode's reward.

Returns are reported as the env's own: the final step's info carries the episode's
unclipped return under `env_episode_return`, which the `episodes.csv` recorder
(`rl_tp.recording.episodes`) records in place of the sum of the clipped rewards.
RLlib's own `episode_return_mean` stays the return of the rewards it trained on.
"""

from __future__ import annotations

from typing import Any

from rl_tp._extras import require

require("box2d")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

OBSERVATION_CLIP = 3.15
OBSERVATION_RANGE = 10.0
REWARD_CLIP = 1.0
ENV_RETURN_INFO_KEY = "env_episode_return"
"""The final step's info key for the unclipped return (the recorder reads the same literal)."""


def clip_and_rescale(observation: np.ndarray, clip: float | None, target_range: float | None) -> np.ndarray:
    """Clip to [-clip, clip] and map that interval linearly onto [-target_range, target_range] (float32)."""
    observation = np.asarray(observation, dtype=np.float32)
    if clip is None:
        return observation
    clipped = np.clip(observation, -clip, clip)
    return clipped if target_range is None else (clipped * np.float32(target_range / clip)).astype(np.float32)


def clip_reward(reward: float, clip: float | None) -> float:
    """The reward clipped to [-clip, clip] (unchanged for None)."""
    return float(reward) if clip is None else float(np.clip(reward, -clip, clip))


class PaperBipedalWalkerEnv(gym.Wrapper):
    """`BipedalWalker-v3` with the authors' observation rescaling and reward clipping."""

    # A class attribute, not the wrapper's property: `gymnasium.make` reads it from the entry point itself.
    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        hardcore: bool = False,
        observation_clip: float | None = OBSERVATION_CLIP,
        observation_range: float | None = OBSERVATION_RANGE,
        reward_clip: float | None = REWARD_CLIP,
        render_mode: str | None = None,
    ) -> None:
        for name, value in (
            ("observation_clip", observation_clip),
            ("observation_range", observation_range),
            ("reward_clip", reward_clip),
        ):
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0):
                raise ValueError(f"{name} must be a number > 0 or null (off), got {value!r}")
        if observation_range is not None and observation_clip is None:
            raise ValueError("observation_range must be null when observation_clip is: it rescales the clipped range")
        super().__init__(gym.make("BipedalWalker-v3", hardcore=hardcore, render_mode=render_mode))
        self._observation_clip = observation_clip
        self._observation_range = observation_range
        self._reward_clip = reward_clip
        self._env_return = 0.0
        if observation_clip is not None:
            bound = observation_range if observation_range is not None else observation_clip
            self.observation_space = gym.spaces.Box(-bound, bound, self.env.observation_space.shape, np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        observation, info = self.env.reset(seed=seed, options=options)
        self._env_return = 0.0
        return self._observe(observation), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        observation, reward, terminated, truncated, info = self.env.step(action)
        self._env_return += float(reward)
        if terminated or truncated:
            info = {**info, ENV_RETURN_INFO_KEY: self._env_return}
        return self._observe(observation), clip_reward(reward, self._reward_clip), terminated, truncated, info

    def _observe(self, observation: np.ndarray) -> np.ndarray:
        return clip_and_rescale(observation, self._observation_clip, self._observation_range)
