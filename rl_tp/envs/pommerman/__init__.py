"""Mini Pommerman: a fast simulator of the OneVsOne rules on 8x8 with two agents.

The RLlib env class is imported lazily so the game core does not pull in Ray.

May import: as `rl_tp.envs`, the foundation modules only.
"""

from rl_tp._extras import require

require("pommerman")

from .agents import RandomAgent, RuleBasedAgent, StaticAgent
from .board import reset
from .core import Result, step
from .env import MiniPommermanEnv
from .features import observe
from .game import play_game
from .jsonio import load_game, save_game, state_from_json, state_to_json
from .render import render_ansi, render_rgb, save_gif
from .state import PommermanState

__all__ = [
    "MiniPommermanEnv",
    "MiniPommermanMultiAgentEnv",
    "PommermanState",
    "RandomAgent",
    "Result",
    "RuleBasedAgent",
    "StaticAgent",
    "load_game",
    "observe",
    "play_game",
    "render_ansi",
    "render_rgb",
    "reset",
    "save_game",
    "save_gif",
    "state_from_json",
    "state_to_json",
    "step",
]


def __getattr__(name: str):
    if name == "MiniPommermanMultiAgentEnv":
        from .multi_agent import MiniPommermanMultiAgentEnv

        return MiniPommermanMultiAgentEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
