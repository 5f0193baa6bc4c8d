"""Board generation statistics over 2,000 seeded boards against RULES.md §5."""

from collections import Counter, deque

import numpy as np
import pytest

from rl_tp.envs.pommerman import reset
from rl_tp.envs.pommerman.board import breathing_room, generate_board, sealed_passages, transform_state

N_BOARDS = 2000


def _reachable(board, start, blocked):
    seen = {start}
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for rr, cc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if 0 <= rr < 8 and 0 <= cc < 8 and (rr, cc) not in seen and board[rr, cc] not in blocked:
                seen.add((rr, cc))
                queue.append((rr, cc))
    return seen


@pytest.fixture(scope="module")
def boards():
    rng = np.random.default_rng(2024)
    return [generate_board(rng) for _ in range(N_BOARDS)]


def test_every_board_is_symmetric_with_exact_counts(boards):
    room = sorted(breathing_room(8))
    for board, _items in boards:
        walls = np.where(board >= 10, 0, board)
        assert np.array_equal(walls, walls.T)  # terrain mirrors across the main diagonal
        counts = Counter(board.ravel().tolist())
        assert counts == {0: 30, 1: 16, 2: 16, 10: 1, 11: 1}
        assert board[1, 1] == 10 and board[6, 6] == 11
        assert all(board[i, i] in (0, 10, 11) for i in range(8))
        assert all(board[p] == 0 for p in room)


def test_items_hide_under_distinct_wood(boards):
    kinds = Counter()
    for board, items in boards:
        hidden = np.argwhere(items)
        assert len(hidden) == 10
        assert all(board[r, c] == 2 for r, c in hidden)
        kinds.update(items[items > 0].tolist())
    total = 10 * N_BOARDS
    for code in (6, 7, 8):
        assert abs(kinds[code] / total - 1 / 3) < 0.02  # uniform over the three kinds


def test_accessibility_statistics_match_section_5_3(boards):
    sealed = Counter(int(sealed_passages(board, 6, 6)) for board, _ in boards)
    assert max(sealed) <= 4
    reference = {0: 0.23, 1: 0.39, 2: 0.24, 3: 0.08, 4: 0.06}
    for k, share in reference.items():
        assert abs(sealed[k] / N_BOARDS - share) < 0.04, (k, sealed[k] / N_BOARDS)
    via_non_rigid = sum((1, 1) in _reachable(b, (6, 6), {1}) for b, _ in boards)
    via_passage = sum((1, 1) in _reachable(b, (6, 6), {1, 2}) for b, _ in boards)
    assert via_non_rigid == N_BOARDS
    assert 0.04 < via_passage / N_BOARDS < 0.11  # about 7% in the reference sample


def test_a_seed_reproduces_a_board_and_reset_state():
    a, b = reset(5), reset(5)
    assert a == b and a.step_count == 0
    assert list(a.agents[0]) == [1, 1, 1, 1, 2, 0] and list(a.agents[1]) == [6, 6, 1, 1, 2, 0]
    assert reset(6) != a


@pytest.mark.parametrize("symmetry", range(8))
def test_symmetries_put_the_agents_in_opposite_corners(symmetry):
    s = transform_state(reset(1), symmetry)
    (r0, c0), (r1, c1) = s.agents[0, :2], s.agents[1, :2]
    assert {r0, c0, r1, c1} <= {1, 6} and r0 != r1 and c0 != c1
    assert s.board[r0, c0] == 10 and s.board[r1, c1] == 11
    assert Counter(s.board.ravel().tolist()) == Counter(reset(1).board.ravel().tolist())


def test_curriculum_boards_and_bad_parameters():
    s = reset(0, board_size=6, num_rigid=4, num_wood=6, num_items=3)
    assert s.board.shape == (6, 6) and (s.board == 1).sum() == 4 and (s.board == 2).sum() == 6
    assert (s.items > 0).sum() == 3
    with pytest.raises(ValueError, match="num_rigid"):
        reset(0, num_rigid=15)
    with pytest.raises(ValueError, match="num_items"):
        reset(0, num_items=17)
    with pytest.raises(ValueError, match="board_size"):
        reset(0, board_size=3)
