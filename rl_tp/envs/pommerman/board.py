"""Board generation (RULES.md §5) from a seeded NumPy generator, and the square's symmetries.

The reference draws from Python's global ``random``; here every draw comes from the
``np.random.Generator`` passed in, so a seed reproduces a board within this project
(boards are samples of the same distribution, not the reference's exact boards, §5.6).
"""

from __future__ import annotations

from functools import cache

import numpy as np
from numba import njit

from . import constants as C
from .state import PommermanState

MIN_BOARD_SIZE = 5
MAX_BOARD_SIZE = 16
_MAX_ATTEMPTS = 100_000


def start_positions(board_size: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """Agent 0 at (1, 1), agent 1 at (n-2, n-2) (§5.1)."""
    return (1, 1), (board_size - 2, board_size - 2)


def breathing_room(board_size: int) -> set[tuple[int, int]]:
    """The cells next to each start that are always passage at reset (§5.1)."""
    m = board_size - 2
    return {(1, 2), (1, 3), (2, 1), (3, 1), (m, m - 1), (m, m - 2), (m - 1, m), (m - 2, m)}


def wall_candidates(board_size: int) -> list[tuple[int, int]]:
    """Off-diagonal cells minus the breathing room, row-major (§5.2): they form mirror pairs."""
    room = breathing_room(board_size)
    return [(r, c) for r in range(board_size) for c in range(board_size) if r != c and (r, c) not in room]


def check_board_params(board_size: int, num_rigid: int, num_wood: int, num_items: int) -> None:
    """Raise a one-line ValueError for parameters no §5 board can satisfy."""
    if not isinstance(board_size, (int, np.integer)) or not MIN_BOARD_SIZE <= board_size <= MAX_BOARD_SIZE:
        raise ValueError(f"board_size must be an int in {MIN_BOARD_SIZE}..{MAX_BOARD_SIZE}; got {board_size!r}")
    room = len(wall_candidates(board_size))
    for name, value in (("num_rigid", num_rigid), ("num_wood", num_wood)):
        if not isinstance(value, (int, np.integer)) or value < 0 or value % 2:
            raise ValueError(f"{name} must be an even int >= 0 (walls come in mirror pairs); got {value!r}")
    if num_rigid + num_wood > room:
        raise ValueError(
            f"num_rigid + num_wood must be <= {room} on a {board_size}x{board_size} board; got {num_rigid + num_wood}"
        )
    if not isinstance(num_items, (int, np.integer)) or not 0 <= num_items <= num_wood:
        raise ValueError(f"num_items must be an int in 0..num_wood ({num_wood}); got {num_items!r}")


@cache
def mirror_pairs(board_size: int) -> np.ndarray:
    """The wall candidates as (pairs, 2, 2) cells ``[(r, c), (c, r)]`` with r < c (§5.2)."""
    return np.array([[(r, c), (c, r)] for r, c in wall_candidates(board_size) if r < c], np.int64)


@njit(cache=True)
def flood_fill(open_cells: np.ndarray, start_row: int, start_col: int) -> np.ndarray:
    """The cells reached from the start (itself included) by steps between neighbours, each into an open cell.

    Shared by the accessibility check (§5.3) and the SimpleAgent's escape test (§10.2).
    """
    n = open_cells.shape[0]
    seen = np.zeros((n, n), np.bool_)
    queue = np.empty((n * n, 2), np.int64)
    queue[0, 0] = start_row
    queue[0, 1] = start_col
    seen[start_row, start_col] = True
    head, tail = 0, 1
    while head < tail:
        r, c = queue[head, 0], queue[head, 1]
        head += 1
        for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < n and 0 <= cc < n and not seen[rr, cc] and open_cells[rr, cc]:
                seen[rr, cc] = True
                queue[tail, 0] = rr
                queue[tail, 1] = cc
                tail += 1
    return seen


@njit(cache=True)
def sealed_passages(board: np.ndarray, start_row: int, start_col: int) -> int:
    """Passage cells not reached by a flood fill from the start through non-rigid cells (§5.3)."""
    reached = flood_fill(board != C.RIGID, start_row, start_col)
    return np.sum((board == C.PASSAGE) & ~reached)


def generate_board(
    rng: np.random.Generator,
    board_size: int = C.BOARD_SIZE,
    num_rigid: int = C.NUM_RIGID,
    num_wood: int = C.NUM_WOOD,
    num_items: int = C.NUM_ITEMS,
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(board, items)``: walls in mirror pairs, the accessibility retry, hidden items."""
    check_board_params(board_size, num_rigid, num_wood, num_items)
    starts = start_positions(board_size)
    pairs = mirror_pairs(board_size)
    for _ in range(_MAX_ATTEMPTS):
        board = np.zeros((board_size, board_size), np.int64)
        for i, pos in enumerate(starts):
            board[pos] = C.AGENT0 + i
        # Drawing one remaining cell uniformly and walling its mirror pair too, again and
        # again, picks pairs uniformly without replacement: a shuffled prefix of the pairs.
        order = pairs[rng.permutation(len(pairs))]
        rigid = order[: num_rigid // 2].reshape(-1, 2)
        wood = order[num_rigid // 2 : (num_rigid + num_wood) // 2].reshape(-1, 2)
        board[rigid[:, 0], rigid[:, 1]] = C.RIGID
        board[wood[:, 0], wood[:, 1]] = C.WOOD
        if sealed_passages(board, starts[1][0], starts[1][1]) <= C.MAX_SEALED_PASSAGES:
            break
    else:
        raise RuntimeError(f"no accessible board in {_MAX_ATTEMPTS} attempts; lower num_rigid")
    items = np.zeros_like(board)
    placed = 0
    while placed < num_items:
        # Draw in batches (one draw per coordinate, §5.4) to keep reset cheap.
        rows = rng.integers(board_size, size=64)
        cols = rng.integers(board_size, size=64)
        items_codes = rng.integers(C.EXTRA_BOMB, C.KICK + 1, size=64)
        for r, c, code in zip(rows, cols, items_codes, strict=True):
            if board[r, c] == C.WOOD and items[r, c] == 0:
                items[r, c] = code
                placed += 1
                if placed == num_items:
                    break
    return board, items


def reset(
    rng: np.random.Generator | int | None = None,
    board_size: int = C.BOARD_SIZE,
    num_rigid: int = C.NUM_RIGID,
    num_wood: int = C.NUM_WOOD,
    num_items: int = C.NUM_ITEMS,
) -> PommermanState:
    """A fresh game (§5.5): a generated board, both agents alive with ammo 1 and strength 2."""
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    board, items = generate_board(rng, board_size, num_rigid, num_wood, num_items)
    state = PommermanState(board_size)
    state.board[:] = board
    state.items[:] = items
    for i, (r, c) in enumerate(start_positions(board_size)):
        state.agents[i, [C.A_ROW, C.A_COL, C.A_ALIVE, C.A_AMMO, C.A_BLAST, C.A_KICK]] = (
            r,
            c,
            1,
            C.START_AMMO,
            C.START_BLAST,
            0,
        )
    return state


def map_cell(r: int, c: int, n: int, symmetry: int) -> tuple[int, int]:
    """Image of cell (r, c) under symmetry ``0..7`` of the square: ``symmetry % 4``
    quarter turns (counter-clockwise, as ``np.rot90``), then a transpose if ``symmetry >= 4``."""
    for _ in range(symmetry % 4):
        r, c = n - 1 - c, r
    if symmetry >= 4:
        r, c = c, r
    return r, c


def transform_state(state: PommermanState, symmetry: int) -> PommermanState:
    """The same game seen through a symmetry of the square (used for random start corners).

    Only valid for a state without bombs or flames (a reset state): moving-bomb directions
    would need remapping too.
    """
    if not 0 <= symmetry < 8:
        raise ValueError(f"symmetry must be an int in 0..7; got {symmetry!r}")
    if state.counts[1] or state.counts[2]:
        raise ValueError("transform_state needs a state without bombs or flames (a reset state)")
    n = state.board_size
    out = state.copy()
    out.board[:] = _apply_symmetry(state.board, symmetry)
    out.items[:] = _apply_symmetry(state.items, symmetry)
    for i in range(state.agents.shape[0]):
        out.agents[i, C.A_ROW], out.agents[i, C.A_COL] = map_cell(
            int(state.agents[i, C.A_ROW]), int(state.agents[i, C.A_COL]), n, symmetry
        )
    return out


def _apply_symmetry(grid: np.ndarray, symmetry: int) -> np.ndarray:
    """The grid image under the symmetry of ``map_cell`` (np.rot90, then a transpose)."""
    out = np.rot90(grid, symmetry % 4)
    return out.T if symmetry >= 4 else out
