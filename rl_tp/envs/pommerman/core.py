"""The step function of RULES.md §6, as one numba kernel over the state arrays.

Every phase of §6 is reproduced in order, including the quirks (stale collision tallies,
kick geometry computed from the entered cell, item loss under overlapping flames), because
published Pommerman results are only comparable on the exact same game.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import IntEnum

import numpy as np
from numba import njit

from . import constants as C
from .state import PommermanState

_DR = np.array(C.DIR_ROW, np.int64)
_DC = np.array(C.DIR_COL, np.int64)

# Result codes returned by the kernel.
ONGOING, AGENT0_WINS, AGENT1_WINS, TIE = 0, 1, 2, 3


class Result(IntEnum):
    """The reference's ``info['result']`` values (RULES.md §6.13); Loss is never used."""

    Win = 0
    Loss = 1
    Tie = 2
    Incomplete = 3


@njit(cache=True, inline="always")
def _is_powerup(code: int) -> bool:
    return code == C.EXTRA_BOMB or code == C.INCR_RANGE or code == C.KICK


@njit(cache=True, inline="always")
def _crossed_before(edges, nedges, r, c, cr, cc, n, kind, index):
    """§6.4: the row of ``edges`` where an earlier mover crossed the edge between (r, c) and
    (cr, cc), else -1 once this crossing is row ``nedges``; returns that row and the new count.

    A mover that stays crosses no edge (-1, count unchanged). A row holds the edge's lower
    and higher cell index, the mover's kind (0 agent, 1 bomb) and its index.
    """
    src = r * n + c
    dst = cr * n + cc
    if src == dst:
        return -1, nedges
    lo = min(src, dst)
    hi = max(src, dst)
    for j in range(nedges):
        if edges[j, 0] == lo and edges[j, 1] == hi:
            return j, nedges
    edges[nedges, 0] = lo
    edges[nedges, 1] = hi
    edges[nedges, 2] = kind
    edges[nedges, 3] = index
    return -1, nedges + 1


@njit(cache=True, inline="always")
def _set_claim(claim, i, r, c):
    claim[i, 0] = r
    claim[i, 1] = c


@njit(cache=True, inline="always")
def _claim(claim, tally, i, r, c):
    """Mover ``i`` claims cell (r, c), and its kind's tally counts the claim."""
    _set_claim(claim, i, r, c)
    tally[r, c] += 1


@njit(cache=True, inline="always")
def _schedule(sched, count, b, r, c):
    """Append "bomb ``b`` goes to (r, c)" as row ``count`` of ``sched``; returns the new count (§6.6)."""
    sched[count, 0] = b
    sched[count, 1] = r
    sched[count, 2] = c
    return count + 1


@njit(cache=True, inline="always")
def _kick_lands(board, tally_a, tally_b, r, c):
    """§6.6: a kicked bomb may go to (r, c): a cell of the board that nothing claims, not a wall or power-up."""
    n = board.shape[0]
    if not (0 <= r < n and 0 <= c < n):
        return False
    code = board[r, c]
    return tally_a[r, c] == 0 and tally_b[r, c] == 0 and not _is_powerup(code) and code != C.RIGID and code != C.WOOD


@njit(cache=True)
def _bounce_collisions(agents, bombs, alive, claim_a, claim_b, tally_a, tally_b, kick_of_agent, kick_of_bomb, others):
    """A collision pass, repeated until nothing changes: §6.5 with ``others`` 1, §6.7 with ``others`` 0.

    A mover goes back to its own cell when the cell it claims is claimed by another of its
    kind, or by more than ``others`` of the other kind, as the stale tallies count claims.
    A kicked bomb is checked even where it stays; a kicker that goes back takes its kick
    back, and a kicked bomb that goes back stops its kicker. §6.5 runs before any kick is
    scheduled, so the same loop serves both passes.
    """
    changed = True
    while changed:
        changed = False
        for a in range(claim_a.shape[0]):
            if not alive[a]:
                continue
            r = agents[a, C.A_ROW]
            c = agents[a, C.A_COL]
            cr = claim_a[a, 0]
            cc = claim_a[a, 1]
            if (cr != r or cc != c) and (tally_a[cr, cc] > 1 or tally_b[cr, cc] > others):
                _claim(claim_a, tally_a, a, r, c)
                changed = True
                b = kick_of_agent[a]
                if b >= 0:
                    _claim(claim_b, tally_b, b, bombs[b, C.B_ROW], bombs[b, C.B_COL])
                    kick_of_agent[a] = -1
                    kick_of_bomb[b] = -1
        for b in range(claim_b.shape[0]):
            r = bombs[b, C.B_ROW]
            c = bombs[b, C.B_COL]
            cr = claim_b[b, 0]
            cc = claim_b[b, 1]
            kicker = kick_of_bomb[b]
            if (cr != r or cc != c or kicker >= 0) and (tally_b[cr, cc] > 1 or tally_a[cr, cc] > others):
                _claim(claim_b, tally_b, b, r, c)
                changed = True
                if kicker >= 0:
                    _claim(claim_a, tally_a, kicker, agents[kicker, C.A_ROW], agents[kicker, C.A_COL])
                    kick_of_agent[kicker] = -1
                    kick_of_bomb[b] = -1


@njit(cache=True)
def step_inplace(board, items, agents, bombs, flames, counts, actions):
    """Advance the state arrays by one step (RULES.md §6.1-§6.13); returns a result code.

    ``actions`` must hold valid codes for living agents (checked by the callers).
    """
    n = board.shape[0]
    na = agents.shape[0]
    nb = counts[C.C_NBOMBS]
    nf = counts[C.C_NFLAMES]

    # §6.1 flames age; expired flames reveal what was underneath.
    k = 0
    for i in range(nf):
        r = flames[i, C.F_ROW]
        c = flames[i, C.F_COL]
        life = flames[i, C.F_LIFE]
        if life == 0:
            if items[r, c] != 0:
                board[r, c] = items[r, c]
                items[r, c] = 0
            else:
                board[r, c] = C.PASSAGE
        else:
            flames[k, C.F_ROW] = r
            flames[k, C.F_COL] = c
            flames[k, C.F_LIFE] = life - 1
            k += 1
    nf = k
    for i in range(nf):
        board[flames[i, C.F_ROW], flames[i, C.F_COL]] = C.FLAMES

    # §6.2 agents declare moves; bombs are laid.
    alive = np.zeros(na, np.bool_)
    claim_a = np.empty((na, 2), np.int64)
    for a in range(na):
        alive[a] = agents[a, C.A_ALIVE] != 0
    for a in range(na):
        r = agents[a, C.A_ROW]
        c = agents[a, C.A_COL]
        claim_a[a, 0] = r
        claim_a[a, 1] = c
        if not alive[a]:
            continue
        board[r, c] = C.PASSAGE
        act = actions[a]
        if act == C.BOMB_ACTION:
            occupied = False
            for b in range(nb):
                if bombs[b, C.B_ROW] == r and bombs[b, C.B_COL] == c:
                    occupied = True
            if not occupied and agents[a, C.A_AMMO] > 0:
                agents[a, C.A_AMMO] -= 1
                bombs[nb, C.B_ROW] = r
                bombs[nb, C.B_COL] = c
                bombs[nb, C.B_OWNER] = a
                bombs[nb, C.B_LIFE] = C.NEW_BOMB_LIFE
                bombs[nb, C.B_BLAST] = agents[a, C.A_BLAST]
                bombs[nb, C.B_DIR] = 0
                nb += 1
        elif act >= 1 and act <= 4:
            rr = r + _DR[act]
            cc = c + _DC[act]
            if 0 <= rr < n and 0 <= cc < n and board[rr, cc] != C.RIGID and board[rr, cc] != C.WOOD:
                claim_a[a, 0] = rr
                claim_a[a, 1] = cc

    # §6.3 moving bombs declare moves.
    claim_b = np.empty((nb, 2), np.int64)
    for b in range(nb):
        r = bombs[b, C.B_ROW]
        c = bombs[b, C.B_COL]
        board[r, c] = C.PASSAGE
        claim_b[b, 0] = r
        claim_b[b, 1] = c
        d = bombs[b, C.B_DIR]
        if d != 0:
            rr = r + _DR[d]
            cc = c + _DC[d]
            if 0 <= rr < n and 0 <= cc < n:
                code = board[rr, cc]
                if not _is_powerup(code) and code != C.RIGID and code != C.WOOD:
                    claim_b[b, 0] = rr
                    claim_b[b, 1] = cc

    # §6.4 swaps: register the edge each mover crosses (agents first, then bombs).
    edges = np.empty((na + nb, 4), np.int64)
    nedges = 0
    for a in range(na):
        if not alive[a]:
            continue
        r, c = agents[a, C.A_ROW], agents[a, C.A_COL]
        found, nedges = _crossed_before(edges, nedges, r, c, claim_a[a, 0], claim_a[a, 1], n, 0, a)
        if found >= 0:
            other = edges[found, 3]
            _set_claim(claim_a, a, r, c)
            _set_claim(claim_a, other, agents[other, C.A_ROW], agents[other, C.A_COL])
    for b in range(nb):
        r, c = bombs[b, C.B_ROW], bombs[b, C.B_COL]
        found, nedges = _crossed_before(edges, nedges, r, c, claim_b[b, 0], claim_b[b, 1], n, 1, b)
        if found >= 0:
            _set_claim(claim_b, b, r, c)
            if edges[found, 2] == 1:
                other = edges[found, 3]
                _set_claim(claim_b, other, bombs[other, C.B_ROW], bombs[other, C.B_COL])

    # §6.5 occupancy tallies (never decremented) and the first collision pass (no kicks yet).
    kick_of_bomb = np.full(nb, -1, np.int64)
    kick_of_agent = np.full(na, -1, np.int64)
    tally_a = np.zeros((n, n), np.int64)
    tally_b = np.zeros((n, n), np.int64)
    for a in range(na):
        if alive[a]:
            tally_a[claim_a[a, 0], claim_a[a, 1]] += 1
    for b in range(nb):
        tally_b[claim_b[b, 0], claim_b[b, 1]] += 1
    _bounce_collisions(agents, bombs, alive, claim_a, claim_b, tally_a, tally_b, kick_of_agent, kick_of_bomb, 1)

    # §6.6 bomb-agent contacts and kicks.
    sched_b = np.empty((nb, 3), np.int64)  # bomb index, target row, target col
    nsb = 0
    sched_a = np.empty(2 * nb + 1, np.int64)
    nsa = 0
    for b in range(nb):
        dr = claim_b[b, 0]
        dc = claim_b[b, 1]
        if tally_a[dr, dc] == 0:
            continue
        agent = -1
        for a in range(na):
            if alive[a] and claim_a[a, 0] == dr and claim_a[a, 1] == dc:
                agent = a
                break
        if agent < 0:
            continue
        br = bombs[b, C.B_ROW]
        bc = bombs[b, C.B_COL]
        if agents[agent, C.A_ROW] == dr and agents[agent, C.A_COL] == dc:
            if dr != br or dc != bc:
                nsb = _schedule(sched_b, nsb, b, br, bc)
            continue
        act = actions[agent]
        tr = dr + _DR[act]
        tc = dc + _DC[act]
        if agents[agent, C.A_KICK] != 0 and _kick_lands(board, tally_a, tally_b, tr, tc):
            tally_b[dr, dc] = 0
            bombs[b, C.B_DIR] = act
            nsb = _schedule(sched_b, nsb, b, tr, tc)
            kick_of_bomb[b] = agent
            kick_of_agent[agent] = b
        else:
            nsb = _schedule(sched_b, nsb, b, br, bc)
            sched_a[nsa] = agent
            nsa += 1
    for i in range(nsb):
        _claim(claim_b, tally_b, sched_b[i, 0], sched_b[i, 1], sched_b[i, 2])
    for i in range(nsa):
        a = sched_a[i]
        _claim(claim_a, tally_a, a, agents[a, C.A_ROW], agents[a, C.A_COL])

    # §6.7 second, stricter collision pass (only if §6.6 scheduled anything).
    if nsb + nsa > 0:
        _bounce_collisions(agents, bombs, alive, claim_a, claim_b, tally_a, tally_b, kick_of_agent, kick_of_bomb, 0)

    # §6.8 movement is committed; power-ups are picked up.
    for b in range(nb):
        if claim_b[b, 0] == bombs[b, C.B_ROW] and claim_b[b, 1] == bombs[b, C.B_COL] and kick_of_bomb[b] < 0:
            bombs[b, C.B_DIR] = 0
        else:
            bombs[b, C.B_ROW] = claim_b[b, 0]
            bombs[b, C.B_COL] = claim_b[b, 1]
    for a in range(na):
        if not alive[a]:
            continue
        r = claim_a[a, 0]
        c = claim_a[a, 1]
        if r == agents[a, C.A_ROW] and c == agents[a, C.A_COL]:
            continue
        agents[a, C.A_ROW] = r
        agents[a, C.A_COL] = c
        code = board[r, c]
        if code == C.EXTRA_BOMB:
            agents[a, C.A_AMMO] = min(agents[a, C.A_AMMO] + 1, C.AMMO_CAP)
        elif code == C.INCR_RANGE:
            agents[a, C.A_BLAST] = min(agents[a, C.A_BLAST] + 1, C.BLAST_CAP)
        elif code == C.KICK:
            agents[a, C.A_KICK] = 1

    # §6.9 bomb timers.
    for b in range(nb):
        bombs[b, C.B_LIFE] -= 1
        if bombs[b, C.B_LIFE] > 0 and board[bombs[b, C.B_ROW], bombs[b, C.B_COL]] == C.FLAMES:
            bombs[b, C.B_LIFE] = 0

    # §6.10 explosions and chain reactions (ammo is refunded as a bomb explodes, §6.11).
    blast = np.zeros((n, n), np.bool_)
    exploding = False
    for b in range(nb):
        if bombs[b, C.B_LIFE] <= 0:
            exploding = True
    while exploding:
        for b in range(nb):
            if bombs[b, C.B_LIFE] > 0:
                continue
            owner = bombs[b, C.B_OWNER]
            agents[owner, C.A_AMMO] = min(agents[owner, C.A_AMMO] + 1, C.AMMO_CAP)
            r = bombs[b, C.B_ROW]
            c = bombs[b, C.B_COL]
            blast[r, c] = True
            reach = bombs[b, C.B_BLAST] - 1
            for d in range(1, 5):
                rr = r
                cc = c
                for _ in range(reach):
                    rr += _DR[d]
                    cc += _DC[d]
                    if rr < 0 or rr >= n or cc < 0 or cc >= n or board[rr, cc] == C.RIGID:
                        break
                    blast[rr, cc] = True
                    if board[rr, cc] == C.WOOD:
                        break
        k = 0
        for b in range(nb):
            if bombs[b, C.B_LIFE] > 0:
                for j in range(6):
                    bombs[k, j] = bombs[b, j]
                k += 1
        nb = k
        exploding = False
        for b in range(nb):
            if blast[bombs[b, C.B_ROW], bombs[b, C.B_COL]]:
                bombs[b, C.B_LIFE] = 0
                exploding = True

    # §6.12 redraw, new flames, deaths.
    for b in range(nb):
        board[bombs[b, C.B_ROW], bombs[b, C.B_COL]] = C.BOMB
    for r in range(n):
        for c in range(n):
            if blast[r, c]:
                flames[nf, C.F_ROW] = r
                flames[nf, C.F_COL] = c
                flames[nf, C.F_LIFE] = C.NEW_FLAME_LIFE
                nf += 1
    for i in range(nf):
        board[flames[i, C.F_ROW], flames[i, C.F_COL]] = C.FLAMES
    for a in range(na):
        if not alive[a]:
            continue
        r = agents[a, C.A_ROW]
        c = agents[a, C.A_COL]
        if board[r, c] == C.FLAMES:
            agents[a, C.A_ALIVE] = 0
        else:
            board[r, c] = C.AGENT0 + a

    # §6.13 counter and outcome.
    counts[C.C_STEP] += 1
    counts[C.C_NBOMBS] = nb
    counts[C.C_NFLAMES] = nf
    return outcome(agents, counts)


@njit(cache=True)
def outcome(agents, counts):
    """Result code of a state (RULES.md §6.13): ONGOING, AGENT0_WINS, AGENT1_WINS or TIE."""
    alive0 = agents[0, C.A_ALIVE] != 0
    alive1 = agents[1, C.A_ALIVE] != 0
    if alive0 and not alive1:
        return AGENT0_WINS
    if alive1 and not alive0:
        return AGENT1_WINS
    if not alive0 or counts[C.C_STEP] >= C.MAX_STEPS:
        return TIE
    return ONGOING


def rewards_of(result: int, step_count: int) -> list[int]:
    """The reward table of RULES.md §6.13 (a double death before step 800 gives [0, 0])."""
    if result == AGENT0_WINS:
        return [1, -1]
    if result == AGENT1_WINS:
        return [-1, 1]
    if result == TIE and step_count >= C.MAX_STEPS:
        return [-1, -1]
    return [0, 0]


def info_of(result: int) -> dict:
    """The reference's info dict for a result code."""
    if result == AGENT0_WINS:
        return {"result": Result.Win, "winners": [0]}
    if result == AGENT1_WINS:
        return {"result": Result.Win, "winners": [1]}
    if result == TIE:
        return {"result": Result.Tie}
    return {"result": Result.Incomplete}


def validate_actions(state: PommermanState, actions: Sequence[int]) -> np.ndarray:
    """Check the joint action (a ValueError for a living agent's invalid code, §3.2)."""
    if len(actions) != C.NUM_AGENTS:
        raise ValueError(f"actions must hold {C.NUM_AGENTS} action codes (one per agent); got {len(actions)}")
    out = np.zeros(C.NUM_AGENTS, np.int64)
    for i, a in enumerate(actions):
        if state.agents[i, C.A_ALIVE] == 0:
            continue
        if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)) or not 0 <= a < C.NUM_ACTIONS:
            raise ValueError(f"actions[{i}] must be an action code in 0..{C.NUM_ACTIONS - 1}; got {a!r}")
        out[i] = a
    return out


def step(state: PommermanState, actions: Sequence[int]) -> tuple[PommermanState, list[int], bool, dict]:
    """Pure step: returns ``(new_state, rewards, done, info)`` and leaves ``state`` untouched."""
    acts = validate_actions(state, actions)
    new = state.copy()
    result = step_inplace(new.board, new.items, new.agents, new.bombs, new.flames, new.counts, acts)
    return new, rewards_of(result, new.step_count), result != ONGOING, info_of(result)
