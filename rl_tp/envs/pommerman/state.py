"""The game state as a handful of int64 NumPy arrays, so numba kernels can step it in place.

A Python object per bomb or flame would make every step allocate; fixed-capacity arrays
with a live count keep the step allocation-free and cheap to copy.
"""

from __future__ import annotations

import numpy as np

from .constants import NUM_AGENTS


class PommermanState:
    """One game state (RULES.md §4).

    Attributes (all ``np.int64``):
        board:  (n, n) board codes (§3.1).
        items:  (n, n) code of the power-up hidden under each wood cell, 0 for none.
        agents: (2, 6) rows ``[row, col, alive, ammo, blast_strength, can_kick]`` in id order.
        bombs:  (n*n, 6) rows ``[row, col, bomber_id, life, blast_strength, direction]``;
                the first ``counts[1]`` rows are the live bombs in laying order.
        flames: (3*n*n, 3) rows ``[row, col, life]``; the first ``counts[2]`` are live.
        counts: (3,) ``[step_count, n_bombs, n_flames]``.
    """

    __slots__ = ("board", "items", "agents", "bombs", "flames", "counts")

    def __init__(self, board_size: int) -> None:
        n = board_size
        self.board = np.zeros((n, n), np.int64)
        self.items = np.zeros((n, n), np.int64)
        self.agents = np.zeros((NUM_AGENTS, 6), np.int64)
        # At most one bomb per cell; flames live 3 states with at most one new flame per
        # cell and step, so 3*n*n bounds the flame list.
        self.bombs = np.zeros((n * n, 6), np.int64)
        self.flames = np.zeros((3 * n * n, 3), np.int64)
        self.counts = np.zeros(3, np.int64)

    @property
    def board_size(self) -> int:
        return int(self.board.shape[0])

    @property
    def step_count(self) -> int:
        return int(self.counts[0])

    @property
    def live_bombs(self) -> np.ndarray:
        """View of the live bomb rows, in laying order."""
        return self.bombs[: self.counts[1]]

    @property
    def live_flames(self) -> np.ndarray:
        """View of the live flame rows, in list order."""
        return self.flames[: self.counts[2]]

    def copy(self) -> PommermanState:
        new = PommermanState.__new__(PommermanState)
        for name in self.__slots__:
            setattr(new, name, getattr(self, name).copy())
        return new

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PommermanState):
            return NotImplemented
        return (
            self.board_size == other.board_size
            and np.array_equal(self.board, other.board)
            and np.array_equal(self.items, other.items)
            and np.array_equal(self.agents, other.agents)
            and np.array_equal(self.counts, other.counts)
            and np.array_equal(self.live_bombs, other.live_bombs)
            and np.array_equal(self.live_flames, other.live_flames)
        )

    __hash__ = None  # mutable
