"""JSON form of game states and saved games, so users can report bugs as replayable files."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import constants as C
from .core import step
from .state import PommermanState

STATE_KEYS = ("step_count", "board", "agents", "bombs", "flames", "items")
GAME_FORMAT = "rl_tp.pommerman.game/1"


def state_to_json(state: PommermanState) -> dict[str, Any]:
    """Plain-JSON dict of a state with exactly the keys of ``STATE_KEYS``."""
    n = state.board_size
    return {
        "step_count": state.step_count,
        "board": state.board.tolist(),
        "agents": [
            {
                "agent_id": i,
                "position": [int(a[C.A_ROW]), int(a[C.A_COL])],
                "is_alive": bool(a[C.A_ALIVE]),
                "ammo": int(a[C.A_AMMO]),
                "blast_strength": int(a[C.A_BLAST]),
                "can_kick": bool(a[C.A_KICK]),
            }
            for i, a in enumerate(state.agents)
        ],
        "bombs": [
            {
                "position": [int(b[C.B_ROW]), int(b[C.B_COL])],
                "bomber_id": int(b[C.B_OWNER]),
                "life": int(b[C.B_LIFE]),
                "blast_strength": int(b[C.B_BLAST]),
                "moving_direction": int(b[C.B_DIR]) or None,
            }
            for b in state.live_bombs
        ],
        "flames": [
            {"position": [int(f[C.F_ROW]), int(f[C.F_COL])], "life": int(f[C.F_LIFE])} for f in state.live_flames
        ],
        "items": [[[r, c], int(state.items[r, c])] for r in range(n) for c in range(n) if state.items[r, c]],
    }


def state_from_json(data: dict[str, Any]) -> PommermanState:
    """Inverse of ``state_to_json``; raises ValueError on a malformed dict."""
    if not isinstance(data, dict) or set(data) != set(STATE_KEYS):
        got = sorted(data) if isinstance(data, dict) else type(data).__name__
        raise ValueError(f"state dict must have exactly the keys {list(STATE_KEYS)}; got {got}")
    board = np.asarray(data["board"], dtype=np.int64)
    if board.ndim != 2 or board.shape[0] != board.shape[1]:
        raise ValueError(f"board must be a square list of lists; got shape {board.shape}")
    if len(data["agents"]) != C.NUM_AGENTS:
        raise ValueError(f"agents must list {C.NUM_AGENTS} agents; got {len(data['agents'])}")
    state = PommermanState(board.shape[0])
    state.board[:] = board
    for i, a in enumerate(data["agents"]):
        if a["agent_id"] != i:
            raise ValueError(f"agents must be in id order; entry {i} has agent_id {a['agent_id']}")
        state.agents[i] = (
            a["position"][0],
            a["position"][1],
            int(a["is_alive"]),
            a["ammo"],
            a["blast_strength"],
            int(a["can_kick"]),
        )
    for i, b in enumerate(data["bombs"]):
        state.bombs[i] = (
            b["position"][0],
            b["position"][1],
            b["bomber_id"],
            b["life"],
            b["blast_strength"],
            b["moving_direction"] or 0,
        )
    for i, f in enumerate(data["flames"]):
        state.flames[i] = (f["position"][0], f["position"][1], f["life"])
    for (r, c), code in data["items"]:
        state.items[r, c] = code
    state.counts[C.C_STEP] = data["step_count"]
    state.counts[C.C_NBOMBS] = len(data["bombs"])
    state.counts[C.C_NFLAMES] = len(data["flames"])
    return state


def save_game(path: str | Path, states: Sequence[PommermanState], actions: Sequence[Sequence[int]]) -> None:
    """Write a game (its states and the joint actions between them) as one JSON file."""
    if len(states) != len(actions) + 1:
        raise ValueError(f"a game needs len(states) == len(actions) + 1; got {len(states)} and {len(actions)}")
    game = {
        "format": GAME_FORMAT,
        "states": [state_to_json(s) for s in states],
        "actions": [[int(a) for a in joint] for joint in actions],
    }
    Path(path).write_text(json.dumps(game, separators=(",", ":")))


def load_game(path: str | Path) -> tuple[list[PommermanState], list[list[int]]]:
    """Read a file written by ``save_game``: ``(states, actions)``."""
    game = json.loads(Path(path).read_text())
    if game.get("format") != GAME_FORMAT:
        raise ValueError(f"{path}: format must be {GAME_FORMAT!r}; got {game.get('format')!r}")
    return [state_from_json(s) for s in game["states"]], game["actions"]


def first_divergence(states: Sequence[PommermanState], actions: Sequence[Sequence[int]]) -> int | None:
    """Replay ``actions`` from ``states[0]``; the index of the first saved state the
    simulator does not reproduce, or None when the whole game replays exactly."""
    state = states[0]
    for t, joint in enumerate(actions):
        state = step(state, joint)[0]
        if state_to_json(state) != state_to_json(states[t + 1]):
            return t + 1
    return None
