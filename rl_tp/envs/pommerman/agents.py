"""Opponents: Static (always Stop), Random (uniform actions) and the rule-based SimpleAgent.

The SimpleAgent (RULES.md §10) runs a breadth-first search every step; it is a numba
kernel so that training against it is not dominated by the opponent's thinking time.
Its randomness comes from a splitmix64 stream seeded through NumPy's SeedSequence, held
in the agent object, so two agents never share a stream and a seed reproduces a game.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import constants as C
from .board import flood_fill
from .state import PommermanState

_INF = 1 << 40
_DEPTH = 10
_MEMORY = 6  # recently visited positions kept by rule 8
_DR = np.array(C.DIR_ROW, np.int64)
_DC = np.array(C.DIR_COL, np.int64)
_SEARCH_ORDER = np.array([C.UP, C.DOWN, C.LEFT, C.RIGHT], np.int64)
# Rule 1 marks the four directions of a bomb on the agent's own cell in this order, not the
# search order; with all four dangerous the first escaping one in marking order is taken.
_OWN_BOMB_ORDER = np.array([C.RIGHT, C.LEFT, C.UP, C.DOWN], np.int64)
_WANDER_ORDER = np.array([C.STOP, C.LEFT, C.RIGHT, C.UP, C.DOWN], np.int64)
_POWERUPS = np.array([C.EXTRA_BOMB, C.INCR_RANGE, C.KICK], np.int64)


def seed_stream(seed: int | None) -> np.ndarray:
    """A one-word splitmix64 state from a seed (entropy from the OS when None)."""
    return np.random.SeedSequence(seed).generate_state(1, np.uint64)


@njit(cache=True)
def next_uniform(rng):
    """A float in [0, 1) from the splitmix64 state ``rng`` (uint64[1]), advancing it."""
    z = rng[0] + np.uint64(0x9E3779B97F4A7C15)
    rng[0] = z
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def _choice(options, count, rng):
    """``random.choice`` over ``options[:count]``: always one draw, even for one option."""
    return options[min(int(next_uniform(rng) * count), count - 1)]


@njit(cache=True, inline="always")
def _passable(code, enemy):
    return (
        code == C.PASSAGE
        or code == C.EXTRA_BOMB
        or code == C.INCR_RANGE
        or code == C.KICK
        or (code >= C.AGENT0 and code != enemy)
    )


@njit(cache=True)
def _escapes(board, nr, nc, reach, enemy):
    """§10.2 rule 1 escape test from (nr, nc) with range ``reach`` on the modified board.

    The reference searches best-first from N through the cells that do not qualify yet (off
    both the row and the column of N, or farther than ``reach`` from it) and stops at the
    first that does. Neither the pop order nor the stop changes the answer, as the first
    qualifying cell on any path is reached through cells that do not qualify: a plain flood
    fill over the passable cells gives the same answer.
    """
    n = board.shape[0]
    open_cells = np.empty((n, n), np.bool_)
    for r in range(n):
        for c in range(n):
            open_cells[r, c] = _passable(board[r, c], enemy)
    reached = flood_fill(open_cells, nr, nc)
    for r in range(n):
        for c in range(n):
            if reached[r, c] and ((r != nr and c != nc) or abs(r - nr) + abs(c - nc) > reach):
                return True
    return False


@njit(cache=True)
def _first_step(prev, n, me, target):
    """Direction of the first step on the parent-pointer path from ``me`` to ``target``."""
    cell = target
    while prev[cell] != me:
        cell = prev[cell]
    dr = cell // n - me // n
    dc = cell % n - me % n
    if dr == -1:
        return C.UP
    if dr == 1:
        return C.DOWN
    if dc == -1:
        return C.LEFT
    return C.RIGHT


@njit(cache=True)
def _nearest(codes, node_code, dist, radius):
    """§10.1 'nearest X within r': the last-scanned of the nearest candidates, or -1."""
    best = _INF
    choice = -1
    for k in range(codes.shape[0]):
        for cell in range(node_code.shape[0]):
            if node_code[cell] == codes[k] and dist[cell] <= radius and dist[cell] <= best:
                best = dist[cell]
                choice = cell
    return choice


@njit(cache=True)
def _in_bomb_line(r, c, bomb_cells, bomb_strengths, count, n):
    for i in range(count):
        br = bomb_cells[i] // n
        bc = bomb_cells[i] % n
        s = bomb_strengths[i]
        if (br == r and abs(bc - c) <= s) or (bc == c and abs(br - r) <= s):
            return True
    return False


@njit(cache=True)
def _bomb_is_safe(node_code, dist, n, me, ammo, strength):
    """§10.2 rule 2: some reachable passage is beyond the own blast or off its lines."""
    if ammo < 1:
        return False
    for cell in range(node_code.shape[0]):
        if node_code[cell] == C.PASSAGE and dist[cell] < _INF:
            if dist[cell] > strength or (cell // n != me // n and cell % n != me % n):
                return True
    return False


@njit(cache=True)
def simple_agent_act(board, bombs, counts, agents, agent_id, recent, memory, rng):
    """One SimpleAgent decision (RULES.md §10) for ``agent_id``.

    ``recent`` (6, 2) and ``memory`` ``[n_recent, last_enemy_direction or -1]`` are the
    agent's memory, ``rng`` its random stream; all three are updated in place.
    """
    n = board.shape[0]
    my_r = agents[agent_id, C.A_ROW]
    my_c = agents[agent_id, C.A_COL]
    me = my_r * n + my_c
    enemy = C.AGENT0 + 1 - agent_id
    ammo = agents[agent_id, C.A_AMMO]
    strength = agents[agent_id, C.A_BLAST]

    # Bomb list from the blast-strength map, row-major (§10.1).
    strength_map = np.zeros(n * n, np.int64)
    for b in range(counts[C.C_NBOMBS]):
        strength_map[bombs[b, C.B_ROW] * n + bombs[b, C.B_COL]] = bombs[b, C.B_BLAST]
    bomb_cells = np.empty(n * n, np.int64)
    bomb_strengths = np.empty(n * n, np.int64)
    nbombs = 0
    for cell in range(n * n):
        if strength_map[cell] != 0:
            bomb_cells[nbombs] = cell
            bomb_strengths[nbombs] = strength_map[cell]
            nbombs += 1

    # Breadth-first search of depth 10 (§10.1); node_code -1 marks a non-node.
    node_code = np.full(n * n, -1, np.int64)
    for r in range(n):
        for c in range(n):
            code = board[r, c]
            if abs(r - my_r) + abs(c - my_c) <= _DEPTH and code != C.FOG and code != C.RIGID and code != C.FLAMES:
                node_code[r * n + c] = code
    dist = np.full(n * n, _INF, np.int64)
    prev = np.full(n * n, -1, np.int64)
    dist[me] = 0
    queue = np.empty(n * n, np.int64)
    queue[0] = me
    head = 0
    tail = 1
    while head < tail:
        cell = queue[head]
        head += 1
        if not _passable(node_code[cell], enemy):
            continue
        r = cell // n
        c = cell % n
        for k in range(4):
            d = _SEARCH_ORDER[k]
            rr = r + _DR[d]
            cc = c + _DC[d]
            if rr < 0 or rr >= n or cc < 0 or cc >= n:
                continue
            nb = rr * n + cc
            if node_code[nb] < 0:
                continue
            new = dist[cell] + 1
            if new < dist[nb]:
                dist[nb] = new
                prev[nb] = cell
                queue[tail] = nb
                tail += 1
            elif new == dist[nb] and next_uniform(rng) < 0.5:
                prev[nb] = cell

    options = np.empty(5, np.int64)

    # Rule 1: danger check.
    danger_dirs = np.empty(4, np.int64)
    danger_strength = np.zeros(5, np.int64)
    ndanger = 0
    for i in range(nbombs):
        cell = bomb_cells[i]
        s = bomb_strengths[i]
        if dist[cell] > s:  # also excludes non-nodes and unreachable bombs (INF)
            continue
        br = cell // n
        bc = cell % n
        marks = np.empty(4, np.int64)
        nmarks = 0
        if cell == me:
            for k in range(4):
                marks[k] = _OWN_BOMB_ORDER[k]
            nmarks = 4
        elif br == my_r:
            marks[0] = C.RIGHT if bc > my_c else C.LEFT
            nmarks = 1
        elif bc == my_c:
            marks[0] = C.DOWN if br > my_r else C.UP
            nmarks = 1
        for k in range(nmarks):
            d = marks[k]
            if danger_strength[d] == 0:
                danger_dirs[ndanger] = d
                ndanger += 1
            danger_strength[d] = max(danger_strength[d], s)
    if ndanger > 0:
        nopt = 0
        if ndanger == 4:
            modified = board.copy()
            modified[my_r, my_c] = C.BOMB
            for k in range(ndanger):
                d = danger_dirs[k]
                rr = my_r + _DR[d]
                cc = my_c + _DC[d]
                if rr < 0 or rr >= n or cc < 0 or cc >= n or not _passable(modified[rr, cc], enemy):
                    continue
                if _escapes(modified, rr, cc, danger_strength[d], enemy):
                    options[0] = d
                    nopt = 1
                    break
            if nopt == 0:
                options[0] = C.STOP
                nopt = 1
        else:
            disallowed = np.zeros(5, np.bool_)
            for k in range(4):
                d = _SEARCH_ORDER[k]
                rr = my_r + _DR[d]
                cc = my_c + _DC[d]
                if rr < 0 or rr >= n or cc < 0 or cc >= n:
                    disallowed[d] = True
                    continue
                if danger_strength[d] > 0:
                    continue
                if _passable(board[rr, cc], enemy) or board[rr, cc] == C.FOG:
                    options[nopt] = d
                    nopt += 1
            if nopt == 0:
                for k in range(ndanger):
                    if not disallowed[danger_dirs[k]]:
                        options[nopt] = danger_dirs[k]
                        nopt += 1
            if nopt == 0:
                options[0] = C.STOP
                nopt = 1
        return _choice(options, nopt, rng)

    # Rule 3: attack an adjacent enemy.
    for cell in range(n * n):
        if node_code[cell] == enemy and dist[cell] == 1:
            if _bomb_is_safe(node_code, dist, n, me, ammo, strength):
                return C.BOMB_ACTION
            break

    # Rule 4: approach the enemy.
    enemies = np.array([enemy], np.int64)
    target = _nearest(enemies, node_code, dist, 3)
    if target >= 0:
        d = _first_step(prev, n, me, target)
        if d != memory[1] or next_uniform(rng) < 0.5:
            memory[1] = d
            return d

    # Rule 5: a power-up within 2.
    target = _nearest(_POWERUPS, node_code, dist, 2)
    if target >= 0:
        return _first_step(prev, n, me, target)

    # Rule 6: wood next to the agent.
    woods = np.array([C.WOOD], np.int64)
    if _nearest(woods, node_code, dist, 1) >= 0:
        return C.BOMB_ACTION if _bomb_is_safe(node_code, dist, n, me, ammo, strength) else C.STOP

    # Rule 7: approach wood within 2 unless the step lands in a bomb line.
    target = _nearest(woods, node_code, dist, 2)
    if target >= 0:
        d = _first_step(prev, n, me, target)
        if not _in_bomb_line(my_r + _DR[d], my_c + _DC[d], bomb_cells, bomb_strengths, nbombs, n):
            return d

    # Rule 8: wander.
    nopt = 0
    for k in range(5):
        d = _WANDER_ORDER[k]
        rr = my_r + _DR[d]
        cc = my_c + _DC[d]
        if (
            0 <= rr < n
            and 0 <= cc < n
            and _passable(board[rr, cc], enemy)
            and not _in_bomb_line(rr, cc, bomb_cells, bomb_strengths, nbombs, n)
        ):
            options[nopt] = d
            nopt += 1
    fresh = np.empty(5, np.int64)
    nfresh = 0
    for k in range(nopt):
        rr = my_r + _DR[options[k]]
        cc = my_c + _DC[options[k]]
        visited = False
        for j in range(memory[0]):
            if recent[j, 0] == rr and recent[j, 1] == cc:
                visited = True
        if not visited:
            fresh[nfresh] = options[k]
            nfresh += 1
    if nfresh > 0:
        options[:nfresh] = fresh[:nfresh]
        nopt = nfresh
    if nopt > 1 and options[0] == C.STOP:
        options[: nopt - 1] = options[1:nopt].copy()
        nopt -= 1
    if nopt == 0:
        options[0] = C.STOP
        nopt = 1
    if memory[0] == _MEMORY:
        recent[: _MEMORY - 1] = recent[1:].copy()
        memory[0] -= 1
    recent[memory[0], 0] = my_r
    recent[memory[0], 1] = my_c
    memory[0] += 1
    return _choice(options, nopt, rng)


class StaticAgent:
    """The paper's Static opponent: always Stop (RULES.md §7)."""

    def reset(self, seed: int | None = None) -> None:
        """Nothing to forget; accepted for interface parity."""

    def act(self, state: PommermanState, agent_id: int) -> int:
        return C.STOP


class RandomAgent:
    """Uniform over the 6 actions, from a seeded NumPy generator (RULES.md §7)."""

    _BATCH = 1024

    def __init__(self, seed: int | None = None) -> None:
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        """Reseed when a seed is given (a Random agent has no other memory)."""
        if seed is not None or not hasattr(self, "_rng"):
            self._rng = np.random.default_rng(seed)
            self._buffer = self._rng.integers(C.NUM_ACTIONS, size=self._BATCH).tolist()

    def act(self, state: PommermanState, agent_id: int) -> int:
        # Batched draws: one generator call per 1024 actions keeps this off the profile.
        if not self._buffer:
            self._buffer = self._rng.integers(C.NUM_ACTIONS, size=self._BATCH).tolist()
        return self._buffer.pop()


class RuleBasedAgent:
    """Re-implementation of the reference SimpleAgent (RULES.md §10).

    Deviation on purpose: ``reset()`` clears the per-episode memory (recently visited
    cells, last enemy direction), which the reference never clears (§10 quirk), so that
    episodes are independent and reproducible.
    """

    def __init__(self, seed: int | None = None) -> None:
        self._rng = seed_stream(seed)
        self._recent = np.zeros((_MEMORY, 2), np.int64)
        self._memory = np.array([0, -1], np.int64)

    def reset(self, seed: int | None = None) -> None:
        """Forget the episode memory; reseed the random stream when a seed is given."""
        if seed is not None:
            self._rng = seed_stream(seed)
        self._recent[:] = 0
        self._memory[:] = (0, -1)

    @property
    def recent_positions(self) -> list[tuple[int, int]]:
        """The recently visited cells remembered by rule 8, oldest first."""
        return [tuple(int(v) for v in p) for p in self._recent[: self._memory[0]]]

    def act(self, state: PommermanState, agent_id: int) -> int:
        """The action for ``agent_id``; a dead agent gets Stop without thinking (§7)."""
        if agent_id not in (0, 1):
            raise ValueError(f"agent_id must be 0 or 1; got {agent_id!r}")
        if state.agents[agent_id, C.A_ALIVE] == 0:
            return C.STOP
        return int(
            simple_agent_act(
                state.board, state.bombs, state.counts, state.agents, agent_id, self._recent, self._memory, self._rng
            )
        )


OPPONENTS = {"static": StaticAgent, "random": RandomAgent, "rule_based": RuleBasedAgent}


def make_opponent(name: str, seed: int | None = None) -> StaticAgent | RandomAgent | RuleBasedAgent:
    """The opponent called ``name`` (one of ``OPPONENTS``)."""
    if name not in OPPONENTS:
        raise ValueError(f"opponent must be one of {sorted(OPPONENTS)}; got {name!r}")
    return StaticAgent() if name == "static" else OPPONENTS[name](seed)
