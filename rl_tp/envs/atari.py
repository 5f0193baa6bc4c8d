"""The paper's Atari setting on ALE, as one gymnasium env: `rl_tp/PaperAtari-v0`.

- Sticky actions: ALE repeats the previous action with probability 0.25 on
  every emulator frame (`repeat_action_probability=0.25`, the v5 default).
- Stochastic frame skipping: each agent step runs k ALE frames, k drawn
  uniformly from {2, 3, 4} with this env's RNG (seeded by `reset(seed=...)`).
- The observation is the pixel-wise max of the step's last two grayscale
  frames (removes sprite flicker, which a single-frame agent would otherwise
  see as objects vanishing), resized to 80x80 with area interpolation and
  scaled to [0, 1]: float32 of shape (1, 80, 80), channels-first as the
  `paper_atari` encoder reads it. One frame per step; the LSTM carries history.
- Rewards are the raw game scores summed over the skipped frames (no clipping).
- The episode ends at game over, not at the loss of a life; ALE's own
  108,000-frame cap truncates it, and `gymnasium.make(..., max_episode_steps=N)`
  adds a step limit.
"""

from __future__ import annotations

from typing import Any

from rl_tp._extras import require

require("atari")

import ale_py  # noqa: E402
import cv2  # noqa: E402
import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

PAPER_ATARI_ENV_ID = "rl_tp/PaperAtari-v0"
FRAME_SIZE = 80
STICKY_ACTION_PROBABILITY = 0.25
FRAME_SKIP_RANGE = (2, 4)


class PaperAtariEnv(gym.Env):
    """`ALE/<game>-v5` with the paper's sticky actions, stochastic frame skip and 80x80 grayscale frames."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        game: str = "Pong",
        frame_skip: tuple[int, int] = FRAME_SKIP_RANGE,
        repeat_action_probability: float = STICKY_ACTION_PROBABILITY,
    ) -> None:
        min_skip, max_skip = frame_skip
        if not 1 <= min_skip <= max_skip:
            raise ValueError(f"frame_skip must be (min, max) with 1 <= min <= max, got {frame_skip}")
        gym.register_envs(ale_py)
        self.game = game
        self._frame_skip = (min_skip, max_skip)
        self._ale_env = gym.make(
            f"ALE/{game}-v5",
            frameskip=1,
            repeat_action_probability=repeat_action_probability,
            full_action_space=False,
            obs_type="grayscale",
        )
        self.action_space = self._ale_env.action_space
        self.observation_space = gym.spaces.Box(0.0, 1.0, (1, FRAME_SIZE, FRAME_SIZE), np.float32)
        self._last_frame: np.ndarray | None = None

    @property
    def ale(self) -> ale_py.ALEInterface:
        """The emulator (frame counters, lives, settings)."""
        return self._ale_env.unwrapped.ale

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        frame, info = self._ale_env.reset(seed=seed, options=options)
        self._last_frame = frame
        return self._observe(frame, frame), info

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        skip = int(self.np_random.integers(self._frame_skip[0], self._frame_skip[1] + 1))
        total_reward = 0.0
        previous_frame = self._last_frame
        terminated = truncated = False
        info: dict[str, Any] = {}
        for _ in range(skip):
            frame, reward, terminated, truncated, info = self._ale_env.step(action)
            total_reward += float(reward)
            previous_frame, self._last_frame = self._last_frame, frame
            if terminated or truncated:
                break
        return self._observe(previous_frame, self._last_frame), total_reward, terminated, truncated, info

    def close(self) -> None:
        self._ale_env.close()
        super().close()

    @staticmethod
    def _observe(previous_frame: np.ndarray, frame: np.ndarray) -> np.ndarray:
        pooled = np.maximum(previous_frame, frame)
        small = cv2.resize(pooled, (FRAME_SIZE, FRAME_SIZE), interpolation=cv2.INTER_AREA)
        return (small.astype(np.float32) / 255.0)[None]


def register_atari_envs() -> None:
    """Register `rl_tp/PaperAtari-v0` (kwargs: `game`, `frame_skip`, ...) with gymnasium; idempotent."""
    gym.register_envs(ale_py)
    if PAPER_ATARI_ENV_ID not in gym.registry:
        gym.register(id=PAPER_ATARI_ENV_ID, entry_point="rl_tp.envs.atari:PaperAtariEnv")
