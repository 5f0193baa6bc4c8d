"""Playing whole games between agent objects (for GIFs, saved games and benchmarks)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from .board import reset
from .core import step
from .state import PommermanState


class Agent(Protocol):
    def reset(self, seed: int | None = None) -> None: ...

    def act(self, state: PommermanState, agent_id: int) -> int: ...


def play_game(
    agents: Sequence[Agent], seed: int | None = None
) -> tuple[list[PommermanState], list[list[int]], list[int]]:
    """Play one game from a board seeded with ``seed`` (official corners) until done.

    Returns ``(states, actions, rewards)``; every state is kept so the game can be saved
    with ``save_game`` or drawn with ``save_gif``.
    """
    if len(agents) != 2:
        raise ValueError(f"agents must hold 2 agents (ids 0 and 1); got {len(agents)}")
    rng = np.random.default_rng(seed)
    state = reset(rng)
    for agent in agents:
        agent.reset(seed=int(rng.integers(2**63)))
    states, actions = [state], []
    done = False
    rewards = [0, 0]
    while not done:
        joint = [agent.act(state, i) for i, agent in enumerate(agents)]
        state, rewards, done, _ = step(state, joint)
        states.append(state)
        actions.append(joint)
    return states, actions, rewards
