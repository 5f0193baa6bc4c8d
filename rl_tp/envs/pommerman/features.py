"""The paper's 22 observation planes, channels first, from one agent's point of view.

Planes (all in [0, 1]); the README documents the same table:
  0 passage, 1 rigid, 2 wood, 3 bomb (every live bomb, including one under an agent),
  4 flames, 5 ExtraBomb, 6 IncrRange, 7 Kick (power-ups on the board),
  8 own position, 9 enemy position (while alive),
  10 bomb blast strength / 10, 11 bomb life / 9, 12 bomb moving direction / 4 (action code),
  13 flame remaining life (life + 1) / 3 (newest flame wins, as the reference's flame_life),
  14-16 own ammo / 10, own blast strength / 10, own kick (constant planes),
  17-19 the same for the enemy,
  20 bombs laid by the agent itself, 21 bombs laid by the enemy.
The step counter is deliberately absent: it would give the terminal-prediction head its target.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import constants as C
from .core import step_inplace
from .state import PommermanState

NUM_PLANES = 22
PLANE_NAMES = (
    "passage",
    "rigid",
    "wood",
    "bomb",
    "flames",
    "extra_bomb",
    "incr_range",
    "kick",
    "own_position",
    "enemy_position",
    "bomb_blast_strength",
    "bomb_life",
    "bomb_moving_direction",
    "flame_life",
    "own_ammo",
    "own_blast_strength",
    "own_can_kick",
    "enemy_ammo",
    "enemy_blast_strength",
    "enemy_can_kick",
    "own_bombs",
    "enemy_bombs",
)
_MAX_VISIBLE_BOMB_LIFE = C.NEW_BOMB_LIFE - 1
_FLAME_STATES = C.NEW_FLAME_LIFE + 1
# The plane (0-7) marking each board code's cells, -1 for none: bomb cells (plane 3) come from
# the bomb list, agents' (8, 9) from the agent rows, and fog and codes past AGENT0 have no plane.
_BOARD_PLANES = {C.PASSAGE: 0, C.RIGID: 1, C.WOOD: 2, C.FLAMES: 4, C.EXTRA_BOMB: 5, C.INCR_RANGE: 6, C.KICK: 7}
_CODE_PLANE = np.array([_BOARD_PLANES.get(code, -1) for code in range(C.AGENT0)], np.int64)


@njit(cache=True)
def write_planes(board, agents, bombs, flames, counts, me, out):
    """Fill ``out`` (22, n, n) float32 with agent ``me``'s planes."""
    n = board.shape[0]
    out[:] = 0.0
    for r in range(n):
        for c in range(n):
            code = board[r, c]
            if 0 <= code < _CODE_PLANE.shape[0] and _CODE_PLANE[code] >= 0:
                out[_CODE_PLANE[code], r, c] = 1.0
    for b in range(counts[C.C_NBOMBS]):
        r = bombs[b, C.B_ROW]
        c = bombs[b, C.B_COL]
        out[3, r, c] = 1.0
        out[10, r, c] = bombs[b, C.B_BLAST] / C.BLAST_CAP
        out[11, r, c] = bombs[b, C.B_LIFE] / _MAX_VISIBLE_BOMB_LIFE
        out[12, r, c] = bombs[b, C.B_DIR] / 4.0
        out[20 if bombs[b, C.B_OWNER] == me else 21, r, c] = 1.0
    for i in range(counts[C.C_NFLAMES]):
        out[13, flames[i, C.F_ROW], flames[i, C.F_COL]] = (flames[i, C.F_LIFE] + 1) / _FLAME_STATES
    for k in range(2):
        a = me if k == 0 else 1 - me
        if agents[a, C.A_ALIVE]:
            out[8 + k, agents[a, C.A_ROW], agents[a, C.A_COL]] = 1.0
        out[14 + 3 * k] = agents[a, C.A_AMMO] / C.AMMO_CAP
        out[15 + 3 * k] = agents[a, C.A_BLAST] / C.BLAST_CAP
        out[16 + 3 * k] = 1.0 if agents[a, C.A_KICK] else 0.0


@njit(cache=True)
def step_and_observe(board, items, agents, bombs, flames, counts, actions, me, out):
    """One in-place step followed by agent ``me``'s planes: the env's single hot call."""
    result = step_inplace(board, items, agents, bombs, flames, counts, actions)
    write_planes(board, agents, bombs, flames, counts, me, out)
    return result


def observe(state: PommermanState, agent_id: int) -> np.ndarray:
    """Agent ``agent_id``'s (22, n, n) float32 planes of ``state``."""
    n = state.board_size
    out = np.empty((NUM_PLANES, n, n), np.float32)
    write_planes(state.board, state.agents, state.bombs, state.flames, state.counts, agent_id, out)
    return out
