"""RLlib MultiAgentEnv of mini Pommerman, for self-play and play against frozen policies.

Both agents act every step; each observes its own 22 planes (features.py). Agent ids are
``"agent_0"`` and ``"agent_1"`` (the game's ids 0 and 1, so agent_0 moves first in the
rules' processing order); ``policy_mapping_fn`` decides who plays which.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from ray.rllib.env.multi_agent_env import MultiAgentEnv

from .board import check_board_params, transform_state
from .board import reset as new_game
from .constants import A_ALIVE, BOARD_SIZE, MAX_STEPS, NUM_ACTIONS, NUM_ITEMS, NUM_RIGID, NUM_WOOD
from .core import ONGOING, info_of, rewards_of, step_inplace, validate_actions
from .env import START_CORNERS
from .features import NUM_PLANES, observe
from .render import render_ansi, render_rgb
from .state import PommermanState

AGENT_IDS = ("agent_0", "agent_1")


class MiniPommermanMultiAgentEnv(MultiAgentEnv):
    """Config keys (all optional): ``start_corners`` ("random" applies a random symmetry
    of the square at reset, "official" keeps agent 0 at (1, 1)), ``board_size``,
    ``num_rigid``, ``num_wood``, ``num_items``, ``render_mode`` ("ansi" or "rgb_array")."""

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 8}
    _CONFIG_KEYS = ("start_corners", "board_size", "num_rigid", "num_wood", "num_items", "render_mode")

    def __init__(self, config: dict[str, Any] | None = None) -> None:
        config = dict(config or {})
        unknown = sorted(set(config) - set(self._CONFIG_KEYS))
        if unknown:
            raise ValueError(f"config keys must be among {list(self._CONFIG_KEYS)}; got {unknown}")
        self.start_corners = config.get("start_corners", "random")
        if self.start_corners not in START_CORNERS:
            raise ValueError(f"start_corners must be one of {list(START_CORNERS)}; got {self.start_corners!r}")
        self.render_mode = config.get("render_mode")
        if self.render_mode is not None and self.render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None; got {self.render_mode!r}"
            )
        self.board_params = {
            "board_size": config.get("board_size", BOARD_SIZE),
            "num_rigid": config.get("num_rigid", NUM_RIGID),
            "num_wood": config.get("num_wood", NUM_WOOD),
            "num_items": config.get("num_items", NUM_ITEMS),
        }
        check_board_params(**self.board_params)
        n = self.board_params["board_size"]
        self.possible_agents = list(AGENT_IDS)
        self.agents = list(AGENT_IDS)
        obs_space = gym.spaces.Box(0.0, 1.0, (NUM_PLANES, n, n), np.float32)
        self.observation_spaces = {aid: obs_space for aid in AGENT_IDS}
        self.action_spaces = {aid: gym.spaces.Discrete(NUM_ACTIONS) for aid in AGENT_IDS}
        super().__init__()
        self.state: PommermanState | None = None
        self._rng = np.random.default_rng()

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        state = new_game(self._rng, **self.board_params)
        if self.start_corners == "random":
            state = transform_state(state, int(self._rng.integers(8)))
        self.state = state
        self.agents = list(AGENT_IDS)
        return self._observations(), {aid: {"step_count": 0} for aid in AGENT_IDS}

    def step(self, action_dict: dict) -> tuple[dict, dict, dict, dict, dict]:
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        missing = [aid for aid in self.agents if aid not in action_dict]
        if missing:
            raise ValueError(f"action_dict must hold an action for each of {self.agents}; missing {missing}")
        s = self.state
        joint = [int(action_dict[aid]) if aid in action_dict else 0 for aid in AGENT_IDS]
        acts = validate_actions(s, joint)
        result = step_inplace(s.board, s.items, s.agents, s.bombs, s.flames, s.counts, acts)
        steps = s.step_count
        rewards = rewards_of(result, steps)
        done = result != ONGOING
        terminated = done and bool(s.agents[0, A_ALIVE] == 0 or s.agents[1, A_ALIVE] == 0)
        truncated = done and not terminated and steps >= MAX_STEPS
        info = info_of(result)
        info["step_count"] = steps
        if done:
            self.agents = []
        return (
            self._observations(),
            {aid: float(rewards[i]) for i, aid in enumerate(AGENT_IDS)},
            {**{aid: terminated for aid in AGENT_IDS}, "__all__": terminated},
            {**{aid: truncated for aid in AGENT_IDS}, "__all__": truncated},
            {aid: dict(info) for aid in AGENT_IDS},
        )

    def _observations(self) -> dict[str, np.ndarray]:
        return {aid: observe(self.state, i) for i, aid in enumerate(AGENT_IDS)}

    def render(self) -> str | np.ndarray | None:
        if self.render_mode is None or self.state is None:
            return None
        return render_ansi(self.state) if self.render_mode == "ansi" else render_rgb(self.state)
