"""Gymnasium environment: one learner against a built-in opponent on mini Pommerman."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from .agents import OPPONENTS, make_opponent
from .board import check_board_params, transform_state
from .board import reset as new_game
from .constants import A_ALIVE, BOARD_SIZE, MAX_STEPS, NUM_ACTIONS, NUM_ITEMS, NUM_RIGID, NUM_WOOD
from .core import ONGOING, info_of, rewards_of
from .features import NUM_PLANES, observe, step_and_observe
from .render import render_ansi, render_rgb
from .state import PommermanState

START_CORNERS = ("random", "official")


class MiniPommermanEnv(gym.Env):
    """Two-player 8x8 Pommerman (OneVsOne rules) for a single learning agent.

    Rewards are the learner's entries of the official table (RULES.md §6.13): +1 win, -1
    loss, 0 for a double death before step 800, -1 at the 800-step limit. ``terminated``
    is set when an agent dies, ``truncated`` when step 800 is reached with both alive.

    With ``start_corners="random"`` each reset applies a random symmetry of the square to
    the board and makes the learner agent 0 or 1 at random, so the learner starts in any
    corner and sometimes moves first in the rules' id order (as in the paper).
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 8}

    def __init__(
        self,
        opponent: str = "rule_based",
        start_corners: str = "random",
        board_size: int = BOARD_SIZE,
        num_rigid: int = NUM_RIGID,
        num_wood: int = NUM_WOOD,
        num_items: int = NUM_ITEMS,
        render_mode: str | None = None,
    ) -> None:
        if opponent not in OPPONENTS:
            raise ValueError(f"opponent must be one of {sorted(OPPONENTS)}; got {opponent!r}")
        if start_corners not in START_CORNERS:
            raise ValueError(f"start_corners must be one of {list(START_CORNERS)}; got {start_corners!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None; got {render_mode!r}")
        check_board_params(board_size, num_rigid, num_wood, num_items)
        self.opponent_name = opponent
        self.start_corners = start_corners
        self.board_params = {
            "board_size": board_size,
            "num_rigid": num_rigid,
            "num_wood": num_wood,
            "num_items": num_items,
        }
        self.render_mode = render_mode
        self.observation_space = gym.spaces.Box(0.0, 1.0, (NUM_PLANES, board_size, board_size), np.float32)
        self.action_space = gym.spaces.Discrete(NUM_ACTIONS)
        self.opponent = make_opponent(opponent)
        self.state: PommermanState | None = None
        self.learner_id = 0
        self._actions = np.zeros(2, np.int64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        state = new_game(self.np_random, **self.board_params)
        if self.start_corners == "random":
            state = transform_state(state, int(self.np_random.integers(8)))
            self.learner_id = int(self.np_random.integers(2))
        else:
            self.learner_id = 0
        self.state = state
        self.opponent.reset(seed=int(self.np_random.integers(2**63)))
        return observe(state, self.learner_id), {"learner_id": self.learner_id, "step_count": 0}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        if (
            isinstance(action, (bool, np.bool_))
            or not isinstance(action, (int, np.integer))
            or not 0 <= action < NUM_ACTIONS
        ):
            raise ValueError(f"action must be an action code in 0..{NUM_ACTIONS - 1}; got {action!r}")
        s = self.state
        me = self.learner_id
        self._actions[me] = action
        self._actions[1 - me] = self.opponent.act(s, 1 - me)
        obs = np.empty(self.observation_space.shape, np.float32)
        result = step_and_observe(s.board, s.items, s.agents, s.bombs, s.flames, s.counts, self._actions, me, obs)
        steps = int(s.counts[0])
        if result == ONGOING:
            return obs, 0.0, False, False, {"learner_id": me, "step_count": steps}
        terminated = bool(s.agents[0, A_ALIVE] == 0 or s.agents[1, A_ALIVE] == 0)
        info = info_of(result)
        info.update(learner_id=me, step_count=steps)
        reward = float(rewards_of(result, steps)[me])
        return obs, reward, terminated, not terminated and steps >= MAX_STEPS, info

    def render(self) -> str | np.ndarray | None:
        if self.render_mode is None or self.state is None:
            return None
        return render_ansi(self.state) if self.render_mode == "ansi" else render_rgb(self.state)
