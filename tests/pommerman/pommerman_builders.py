"""Hand-built states for the rule tests: a board drawn as text plus explicit overrides."""

from __future__ import annotations

from rl_tp.envs.pommerman import state_from_json
from rl_tp.envs.pommerman.state import PommermanState

CODES = {".": 0, "#": 1, "+": 2, "o": 3, "*": 4, "b": 6, "r": 7, "k": 8, "0": 10, "1": 11}


def make_state(
    rows: list[str], agents: dict | None = None, bombs=(), flames=(), items=(), step_count: int = 0
) -> PommermanState:
    """``rows`` uses ``. # + o * b r k 0 1`` (see CODES). Agents default to the cells drawn
    as 0 and 1 (alive, ammo 1, strength 2, no kick); ``agents`` maps an id to overrides.
    Bombs are dicts with at least ``position``; they default to bomber 0, life 9,
    strength 2, not moving."""
    board = [[CODES[ch] for ch in row] for row in rows]
    found = {int(ch): [r, c] for r, row in enumerate(rows) for c, ch in enumerate(row) if ch in "01"}
    agent_list = []
    for i in range(2):
        a = {
            "agent_id": i,
            "position": found.get(i, [0, 0]),
            "is_alive": True,
            "ammo": 1,
            "blast_strength": 2,
            "can_kick": False,
        }
        a.update((agents or {}).get(i, {}))
        agent_list.append(a)
    bomb_list = [{"bomber_id": 0, "life": 9, "blast_strength": 2, "moving_direction": None, **b} for b in bombs]
    flame_list = [{"life": 2, **f} for f in flames]
    return state_from_json(
        {
            "step_count": step_count,
            "board": board,
            "agents": agent_list,
            "bombs": bomb_list,
            "flames": flame_list,
            "items": [list(i) for i in items],
        }
    )


def board_text(state: PommermanState) -> list[str]:
    """The board of a state in the same text form."""
    inverse = {v: k for k, v in CODES.items()}
    return ["".join(inverse[int(v)] for v in row) for row in state.board]
