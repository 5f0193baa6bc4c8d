"""MinAtar (Young & Tian, 2019) as one gymnasium env: `rl_tp/MinAtar-v0`.

MinAtar re-implements five Atari games (Breakout, Asterix, Freeway, Seaquest,
Space Invaders) on a 10x10 grid of object planes. A step costs microseconds,
not an emulator frame, so a study can learn on 2 cores; and, as in
Atari, an episode ends when the agent fails (Freeway: when its 2,500 steps
are up), which is what Terminal Prediction predicts.

This env plays MinAtar's own game modules (`minatar/environments/<game>.py`)
but not through `minatar.Environment` nor MinAtar's own gymnasium ids
(`MinAtar/Breakout-v1`, ...), so the choices below are ours, each for a reason:

- **Import:** `import minatar` (and so any `minatar.*` import) runs MinAtar's
  package `__init__`, whose `Environment` module imports matplotlib.pyplot and
  seaborn to draw the screen: 1.7 s on an idle 2-core machine, several times
  that under load (benchmarks/RESULTS.md, session 9), in every process that
  makes the env (every env runner of every trial). The game modules need only numpy,
  so `MinAtarGame` loads them from MinAtar's files without the package and
  re-states `minatar.Environment`'s sticky actions and seeding (MinAtar
  1.0.15); tests/envs/test_minatar_import.py checks it against
  `minatar.Environment` step for step.
- **Observation:** MinAtar's bool state of shape (10, 10, C) (channels last,
  one plane per object kind; C is 4 to 10 by game) as float32 in {0, 1},
  **channels first** (C, 10, 10): rl_tp's conv presets (`minatar`, and
  `paper_pommerman` before it) read (C, H, W), as torch's Conv2d does.
- **Actions:** the game's minimal action set by default
  (`use_minimal_action_set=True`; Breakout 3, Asterix 5, Freeway 3, Seaquest
  6, Space Invaders 4), as the paper's Atari setting plays ALE's minimal sets;
  `False` gives MinAtar's full 6 actions in every game.
- **Sticky actions:** MinAtar's own, with its paper's default: with
  probability `sticky_action_prob=0.1` a step repeats the previous action.
  Difficulty ramping (`difficulty_ramping=True`, MinAtar's default) speeds
  the games up as they go on.
- **Seeding:** `reset(seed=s)` seeds MinAtar's one RNG (the game's and the
  sticky actions'), so a seed gives the same episodes. Every reset also makes
  NOOP the action a sticky step repeats, as ALE does at a reset; otherwise the
  first step of a reseeded episode could repeat the last episode's action.
- **Rewards:** MinAtar's raw rewards (no clipping). `info` is empty.
- **Episode end:** `terminated` when MinAtar's game ends. `max_episode_steps=N`
  truncates an episode at N steps (not when it terminates on that step);
  `gymnasium.make(..., max_episode_steps=N)` and RLlib's `env_config` hand that
  name to gymnasium's `TimeLimit` wrapper instead, which truncates the same.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from rl_tp._extras import require

require("minatar")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

from rl_tp.envs import MINATAR_ENV_ID  # noqa: E402, F401  (the id this env is registered under)

MINATAR_GAMES = ("breakout", "asterix", "freeway", "seaquest", "space_invaders")
STICKY_ACTION_PROBABILITY = 0.1  # MinAtar's default, as in its paper
NOOP = 0  # MinAtar's action 0 in every game
FULL_ACTION_SET_SIZE = 6  # MinAtar's actions in every game: n, l, u, r, d, f


def _load_games() -> dict[str, ModuleType]:
    """MinAtar's game modules, each executed from its file without importing the `minatar` package.

    `importlib.util.find_spec` of a top-level name locates the package without running its
    `__init__` (the one that imports matplotlib and seaborn). Each module is entered in
    `sys.modules` as `_rl_tp_minatar_<game>`, a name without dots, so that pickle finds the
    game classes by name; as importing this module loads all five, a pickled env also loads
    in a fresh process.
    """
    (package_dir,) = importlib.util.find_spec("minatar").submodule_search_locations
    games = {}
    for game in MINATAR_GAMES:
        name = f"_rl_tp_minatar_{game}"
        spec = importlib.util.spec_from_file_location(name, Path(package_dir) / "environments" / f"{game}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
        games[game] = module
    return games


_GAMES = _load_games()


class MinAtarGame:
    """One MinAtar game with MinAtar's sticky actions and single RNG: `minatar.Environment` without its display.

    The same steps as MinAtar 1.0.15's `Environment`, re-stated so that making an env does not
    import matplotlib and seaborn (see the module docstring): one `np.random.RandomState` draws
    the sticky actions and, once seeded, the game's randomness too.
    """

    def __init__(self, game: str, sticky_action_prob: float, difficulty_ramping: bool) -> None:
        self.random = np.random.RandomState()
        self.env = _GAMES[game].Env(ramping=difficulty_ramping)
        self.sticky_action_prob = sticky_action_prob
        self.last_action = NOOP

    def seed(self, seed: int) -> None:
        """One new RNG, seeded, for the sticky actions and the game alike."""
        self.random = np.random.RandomState(seed)
        self.env.random = self.random

    def act(self, action: int) -> tuple[float, bool]:
        """One step; with probability `sticky_action_prob` the previous action is played instead."""
        if self.random.rand() < self.sticky_action_prob:
            action = self.last_action
        self.last_action = action
        return self.env.act(action)

    def reset(self) -> None:
        self.env.reset()

    def state(self) -> np.ndarray:
        """The game's bool (10, 10, C) planes, channels last."""
        return self.env.state()


class MinAtarEnv(gym.Env):
    """One MinAtar game: channels-first float32 planes, the minimal action set, MinAtar's sticky actions."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        game: str = "breakout",
        sticky_action_prob: float = STICKY_ACTION_PROBABILITY,
        difficulty_ramping: bool = True,
        use_minimal_action_set: bool = True,
        max_episode_steps: int | None = None,
    ) -> None:
        """One MinAtar game, played by `MinAtarGame`.

        Args:
            game: one of `MINATAR_GAMES`.
            sticky_action_prob: probability that a step repeats the previous action.
            difficulty_ramping: whether the game speeds up as it goes on (MinAtar's option).
            use_minimal_action_set: the game's own actions only (else MinAtar's 6 in every game).
            max_episode_steps: truncate an episode after this many steps; None: never.

        Raises:
            ValueError: for an unknown `game`, or a `max_episode_steps` below 1.
        """
        if game not in MINATAR_GAMES:
            raise ValueError(f"unknown MinAtar game {game!r}; allowed: {', '.join(MINATAR_GAMES)}")
        if max_episode_steps is not None and max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1 or None, got {max_episode_steps}")
        self.game = game
        self._minatar = MinAtarGame(game, sticky_action_prob, difficulty_ramping)
        game_env = self._minatar.env
        actions = game_env.minimal_action_set() if use_minimal_action_set else range(FULL_ACTION_SET_SIZE)
        self._actions = tuple(int(a) for a in actions)
        self._max_episode_steps = max_episode_steps
        self._steps = 0
        rows, columns, channels = game_env.state_shape()
        self.action_space = gym.spaces.Discrete(len(self._actions))
        self.observation_space = gym.spaces.Box(0.0, 1.0, (channels, rows, columns), np.float32)

    @property
    def minatar(self) -> MinAtarGame:
        """The MinAtar game played (its state, last action, sticky-action probability; the game itself as `.env`)."""
        return self._minatar

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self._minatar.seed(seed)
        self._minatar.last_action = NOOP
        self._minatar.reset()
        self._steps = 0
        return self._observe(), {}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        reward, terminated = self._minatar.act(self._actions[int(action)])
        self._steps += 1
        terminated = bool(terminated)
        truncated = not terminated and self._max_episode_steps is not None and self._steps >= self._max_episode_steps
        return self._observe(), float(reward), terminated, truncated, {}

    def _observe(self) -> np.ndarray:
        return np.ascontiguousarray(self._minatar.state().transpose(2, 0, 1), dtype=np.float32)
