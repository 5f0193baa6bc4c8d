"""The SimpleAgent rules of RULES.md §10, each on a hand-built state."""

import pytest

from rl_tp.envs.pommerman import RuleBasedAgent, StaticAgent, play_game
from tests.pommerman.pommerman_builders import make_state

STOP, UP, DOWN, LEFT, RIGHT, BOMB = range(6)
EMPTY = ["........"] * 8


def with_cells(cells: dict) -> list[str]:
    rows = [list(r) for r in EMPTY]
    for (r, c), ch in cells.items():
        rows[r][c] = ch
    return ["".join(r) for r in rows]


def actions(state, agent_id, seeds=range(20)):
    return {RuleBasedAgent(seed).act(state, agent_id) for seed in seeds}


def test_moves_off_the_line_of_a_bomb_in_reach():
    # bomb two cells to the right (distance 2 <= strength 2): Right is dangerous
    s = make_state(with_cells({(3, 3): "0", (3, 5): "o", (7, 7): "1"}), bombs=[{"position": [3, 5], "bomber_id": 1}])
    assert actions(s, 0) == {UP, DOWN, LEFT}


def test_danger_needs_the_bomb_within_its_strength_and_overrides_power_ups():
    cells = with_cells({(3, 3): "0", (3, 4): "b", (3, 6): "o", (7, 7): "1"})
    # distance 3 > strength 2: no danger, so rule 5 takes the power-up on the right
    assert actions(make_state(cells, bombs=[{"position": [3, 6], "bomber_id": 1}]), 0) == {RIGHT}
    # strength 3 puts the agent in danger: it flees anywhere but right
    danger = make_state(cells, bombs=[{"position": [3, 6], "bomber_id": 1, "blast_strength": 3}])
    assert actions(danger, 0) == {UP, DOWN, LEFT}


# On its own bomb all four directions are dangerous, marked Right, Left, Up, Down (§10.2 rule 1, not the
# search's Up, Down, Left, Right); it takes the first marked direction whose neighbour is passable and from
# which a path leaves the blast. Each board has more than one escaping direction, so the order decides.
# The agent 0 stands on its own bomb; every "o" is a bomb of agent 1.
OWN_BOMB_BOARDS = {
    "open board: Right, though all four escape": (
        RIGHT,
        """
        ........
        ........
        ........
        ...0....
        ........
        ........
        ........
        .......1
        """,
    ),
    "Right walled: Left, though Up and Down escape": (
        LEFT,
        """
        ........
        ........
        ........
        ...0#...
        ........
        ........
        ........
        .......1
        """,
    ),
    "Right a dead end: Left": (
        LEFT,
        """
        ........
        ........
        ....#...
        ...0.#..
        ....#...
        ........
        ........
        .......1
        """,
    ),
    "Right and Left walled: Up before Down": (
        UP,
        """
        ........
        ........
        ........
        ..#0#...
        ........
        ........
        ........
        .......1
        """,
    ),
    # The bomb at (1, 3) comes first in row-major order, so Up is marked before the own bomb's four.
    "a bomb above marks Up first: Up, though Right escapes": (
        UP,
        """
        ........
        ...o....
        ........
        ...0....
        ........
        ........
        ........
        .......1
        """,
    ),
}


@pytest.mark.parametrize("expected, drawing", OWN_BOMB_BOARDS.values(), ids=OWN_BOMB_BOARDS.keys())
def test_on_its_own_bomb_it_takes_the_first_escaping_direction_in_marking_order(expected, drawing):
    rows = drawing.split()
    others = [
        {"position": [r, c], "bomber_id": 1} for r, row in enumerate(rows) for c, ch in enumerate(row) if ch == "o"
    ]
    assert actions(make_state(rows, bombs=[{"position": [3, 3]}, *others]), 0) == {expected}


def test_on_its_own_bomb_in_a_dead_end_it_stops():
    # a 1-wide corridor to the right only, reaching 2 cells: no escape within range 2
    rows = ["########", "#0..####", "########", "......1."] + ["########"] * 4
    s = make_state(rows, bombs=[{"position": [1, 1]}])
    assert actions(s, 0) == {STOP}


# The one-state tests below look alike (`duplicates` pairs two stretches of them), but each checks
# one §10 rule and is named for it, so a failure names the rule; they stay as written.
def test_takes_an_adjacent_power_up():
    s = make_state(with_cells({(3, 3): "0", (3, 2): "k", (7, 7): "1"}))
    assert actions(s, 0) == {LEFT}
    s = make_state(with_cells({(3, 3): "0", (5, 3): "r", (7, 7): "1"}))
    assert actions(s, 0) == {DOWN}


def test_bombs_an_adjacent_enemy_when_it_can_escape():
    s = make_state(with_cells({(3, 3): "0", (3, 4): "1"}))
    assert actions(s, 0) == {BOMB}


def test_does_not_bomb_the_enemy_without_ammo():
    s = make_state(with_cells({(3, 3): "0", (3, 4): "1"}), agents={0: {"ammo": 0}})
    assert BOMB not in actions(s, 0)


def test_bombs_adjacent_wood_and_stops_without_ammo():
    cells = {(3, 3): "0", (3, 4): "+", (0, 7): "1"}
    assert actions(make_state(with_cells(cells)), 0) == {BOMB}
    assert actions(make_state(with_cells(cells), agents={0: {"ammo": 0}}), 0) == {STOP}


def test_approaches_wood_two_cells_away():
    s = make_state(with_cells({(3, 3): "0", (1, 3): "+", (0, 7): "1"}))
    assert actions(s, 0) == {UP}


def test_approaches_an_enemy_within_three():
    s = make_state(with_cells({(3, 3): "0", (3, 6): "1"}))
    assert actions(s, 0) == {RIGHT}


def test_wander_avoids_bomb_lines():
    # a bomb far away (distance 4 > strength) whose lines cover column 5 and row 5
    s = make_state(
        with_cells({(1, 4): "0", (7, 0): "1", (5, 5): "o"}),
        bombs=[{"position": [5, 5], "blast_strength": 10, "bomber_id": 1}],
    )
    seen = actions(s, 0, seeds=range(40))
    assert seen == {UP, DOWN, LEFT}  # Right, (1, 5), is in the bomb's column
    s2 = make_state(with_cells({(1, 1): "0", (7, 7): "1"}))
    assert actions(s2, 0, seeds=range(40)) == {LEFT, RIGHT, UP, DOWN}


def test_random_choices_come_from_its_seeded_generator():
    s = make_state(with_cells({(1, 1): "0", (7, 7): "1"}))

    def sequence(seed):
        agent = RuleBasedAgent(seed)
        out = []
        for _ in range(30):
            agent.reset()
            out.append(agent.act(s, 0))
        return out

    assert sequence(7) == sequence(7)
    assert sequence(7) != sequence(8)
    agent = RuleBasedAgent(7)
    first = [agent.act(s, 0) for _ in range(10)]
    agent.reset(seed=7)
    assert [agent.act(s, 0) for _ in range(10)] == first


def test_reset_clears_the_episode_memory():
    s = make_state(with_cells({(1, 1): "0", (7, 7): "1"}))
    agent = RuleBasedAgent(0)
    for _ in range(8):
        agent.act(s, 0)
    assert agent.recent_positions == [(1, 1)] * 6
    agent.reset()
    assert agent.recent_positions == []


def test_a_dead_agent_stops_and_a_bad_id_raises():
    s = make_state(with_cells({(1, 1): "0", (7, 7): "1"}), agents={0: {"is_alive": False}})
    assert RuleBasedAgent(0).act(s, 0) == STOP
    with pytest.raises(ValueError, match="agent_id"):
        RuleBasedAgent(0).act(s, 2)


def test_beats_the_static_opponent_in_most_games():
    wins = sum(play_game([RuleBasedAgent(), StaticAgent()], seed=seed)[2] == [1, -1] for seed in range(30))
    assert wins >= 20
