"""One test (or a few) per rule of RULES.md §6, on hand-built states."""

import pytest

from rl_tp.envs.pommerman import Result, observe, state_to_json, step
from tests.pommerman.pommerman_builders import board_text, make_state

STOP, UP, DOWN, LEFT, RIGHT, BOMB = range(6)

OPEN = [
    "........",
    ".0......",
    "........",
    "........",
    "........",
    "........",
    "......1.",
    "........",
]


def run(state, joint_actions):
    for joint in joint_actions:
        state, rewards, done, info = step(state, joint)
    return state


def bombs(state):
    return state_to_json(state)["bombs"]


def flames_at(state, r, c):
    return [f["life"] for f in state_to_json(state)["flames"] if f["position"] == [r, c]]


# §6.2 / §2 bomb timer ---------------------------------------------------------------------


def test_bomb_shows_life_9_then_explodes_in_tenth_step():
    s = step(make_state(OPEN), [BOMB, STOP])[0]
    assert bombs(s) == [{"position": [1, 1], "bomber_id": 0, "life": 9, "blast_strength": 2, "moving_direction": None}]
    assert s.agents[0, 3] == 0  # laying costs one ammo at once
    assert s.board[1, 1] == 10  # the agent hides its own bomb (§3.3)
    s = step(s, [RIGHT, STOP])[0]
    s = run(s, [[DOWN, STOP]] * 2)  # agent 0 walks to (3, 2), off the blast
    assert [b["life"] for b in bombs(s)] == [6]
    s = run(s, [[STOP, STOP]] * 5)  # 9 steps since the laying step
    assert [b["life"] for b in bombs(s)] == [1]
    assert s.board[1, 1] == 3
    s = step(s, [STOP, STOP])[0]  # the 10th step counting the laying step
    assert bombs(s) == []
    assert s.step_count == 10
    assert board_text(s)[:3] == [".*......", "***.....", ".*......"]


def test_bomb_refused_on_a_bomb_or_without_ammo():
    s = make_state(OPEN, agents={0: {"ammo": 2}}, bombs=[{"position": [1, 1]}])
    s = step(s, [BOMB, STOP])[0]
    assert len(bombs(s)) == 1 and s.agents[0, 3] == 2
    s = make_state(OPEN, agents={0: {"ammo": 0}})
    assert bombs(step(s, [BOMB, STOP])[0]) == []


def test_invalid_action_of_a_living_agent_raises_but_a_dead_one_is_ignored():
    with pytest.raises(ValueError, match=r"actions\[1\]"):
        step(make_state(OPEN), [STOP, 6])
    dead = make_state(OPEN, agents={1: {"is_alive": False}})
    step(dead, [STOP, 6])


# §6.10 blast shape, walls and chain reactions ---------------------------------------------


def test_blast_strength_reaches_strength_minus_one_cells():
    s = make_state(OPEN, agents={0: {"position": [7, 0]}}, bombs=[{"position": [3, 3], "life": 1, "blast_strength": 3}])
    s.board[1, 1] = 0
    s = step(s, [STOP, STOP])[0]
    assert board_text(s)[1:6] == ["...*....", "...*....", ".*****..", "...*....", "...*...."]


def test_rigid_stops_blast_unmarked_and_wood_is_marked_and_stops_it():
    rows = ["........", ".0......", "........", ".#.o.+..", "........", "........", "......1.", "........"]
    s = make_state(rows, bombs=[{"position": [3, 3], "life": 1, "blast_strength": 4}])
    s = step(s, [STOP, STOP])[0]
    assert board_text(s)[3] == ".#****.."
    assert s.board[3, 0] == 0


def test_chain_reaction_detonates_bombs_in_the_blast_the_same_step():
    s = make_state(
        OPEN,
        agents={0: {"position": [7, 0], "ammo": 0}, 1: {"ammo": 0}},
        bombs=[{"position": [3, 2], "life": 1}, {"position": [3, 3], "life": 8, "bomber_id": 1, "blast_strength": 3}],
    )
    s.board[1, 1] = 0
    s = step(s, [STOP, STOP])[0]
    assert bombs(s) == []
    assert board_text(s)[3] == ".*****.."
    assert list(s.agents[:, 3]) == [1, 1]  # each owner got its bomb back


def test_wood_destroyed_this_step_still_blocks_other_bombs():
    rows = ["........", ".0......", "........", "..o+....", "........", "........", "......1.", "........"]
    s = make_state(rows, bombs=[{"position": [3, 2], "life": 1}, {"position": [3, 1], "life": 1, "blast_strength": 4}])
    s = step(s, [STOP, STOP])[0]
    assert board_text(s)[3] == "****...."


def test_old_flames_do_not_block_a_blast():
    rows = ["........", ".0......", "........", "..o*....", "........", "........", "......1.", "........"]
    s = make_state(
        rows, bombs=[{"position": [3, 2], "life": 1, "blast_strength": 3}], flames=[{"position": [3, 3], "life": 1}]
    )
    s = step(s, [STOP, STOP])[0]
    assert board_text(s)[3] == "*****..."


# §6.1 / §6.12 flames ---------------------------------------------------------------------


def test_flames_visible_for_three_states_with_life_2_1_0():
    s = make_state(OPEN, agents={0: {"position": [7, 0]}}, bombs=[{"position": [3, 3], "life": 1}])
    s.board[1, 1] = 0
    seen = []
    for _ in range(4):
        s = step(s, [STOP, STOP])[0]
        seen.append((int(s.board[3, 3]), flames_at(s, 3, 3), float(observe(s, 0)[13, 3, 3])))
    assert seen[:3] == [(4, [2], 1.0), (4, [1], pytest.approx(2 / 3)), (4, [0], pytest.approx(1 / 3))]
    assert seen[3] == (0, [], 0.0)


def test_wood_reveals_its_item_when_the_flames_expire():
    rows = ["........", ".0......", "........", "..o+....", "...+....", "........", "......1.", "........"]
    s = make_state(rows, agents={0: {"position": [7, 0]}}, bombs=[{"position": [3, 2], "life": 1}], items=[[[3, 3], 8]])
    s.board[1, 1] = 0
    s = step(s, [STOP, STOP])[0]
    assert s.board[3, 3] == 4 and state_to_json(s)["items"] == [[[3, 3], 8]]
    s = run(s, [[STOP, STOP]] * 3)
    assert s.board[3, 3] == 8 and state_to_json(s)["items"] == []
    assert s.board[3, 2] == 0 and s.board[4, 3] == 2


def test_overlapping_flames_lose_the_hidden_item():
    rows = ["........", ".0......", "........", "...*....", "........", "........", "......1.", "........"]
    # former wood hiding an ExtraBomb, burning under an old flame and a younger one
    s = make_state(rows, flames=[{"position": [3, 3], "life": 0}, {"position": [3, 3], "life": 1}], items=[[[3, 3], 6]])
    s = step(s, [STOP, STOP])[0]
    assert s.board[3, 3] == 4 and state_to_json(s)["items"] == [] and flames_at(s, 3, 3) == [0]
    s = step(s, [STOP, STOP])[0]
    assert s.board[3, 3] == 0  # the item is gone for good


def test_walking_into_flames_kills():
    rows = ["........", ".0*.....", "........", "........", "........", "........", "......1.", "........"]
    s = make_state(rows, flames=[{"position": [1, 2], "life": 1}])
    s, rewards, done, info = step(s, [RIGHT, STOP])
    assert not s.agents[0, 2] and done and rewards == [-1, 1]
    assert info == {"result": Result.Win, "winners": [1]}
    assert s.board[1, 2] == 4  # a dead agent is not drawn


# §6.2-§6.8 movement, swaps, contested cells, kicks ---------------------------------------


def test_agents_swapping_cells_both_bounce():
    rows = ["........", ".01.....", "........", "........", "........", "........", "........", "........"]
    s = step(make_state(rows), [RIGHT, LEFT])[0]
    assert board_text(s)[1] == ".01....."


def test_contested_cell_keeps_both_agents_out():
    rows = ["........", ".0.1....", "........", "........", "........", "........", "........", "........"]
    s = step(make_state(rows), [RIGHT, LEFT])[0]
    assert board_text(s)[1] == ".0.1...."


def test_agent_may_follow_a_leaving_agent_but_not_enter_a_staying_one():
    rows = ["........", ".01.....", "........", "........", "........", "........", "........", "........"]
    assert board_text(step(make_state(rows), [RIGHT, RIGHT])[0])[1] == "..01...."
    assert board_text(step(make_state(rows), [RIGHT, STOP])[0])[1] == ".01....."


def test_walls_block_moves_and_the_board_edge_too():
    rows = ["0#......", "+.......", "........", "........", "........", "........", "......1.", "........"]
    s = run(make_state(rows), [[RIGHT, STOP], [DOWN, STOP], [UP, STOP], [LEFT, STOP]])
    assert list(s.agents[0, :2]) == [0, 0]


def test_bomb_blocks_an_agent_without_kick():
    rows = ["........", ".0o.....", "........", "........", "........", "........", "......1.", "........"]
    s = step(make_state(rows, bombs=[{"position": [1, 2]}]), [RIGHT, STOP])[0]
    assert list(s.agents[0, :2]) == [1, 1] and bombs(s)[0]["position"] == [1, 2]


def test_kick_sends_the_bomb_rolling_until_it_hits_a_wall():
    rows = ["........", ".0o...#.", "........", "........", "........", "........", "......1.", "........"]
    s = make_state(rows, agents={0: {"can_kick": True}}, bombs=[{"position": [1, 2], "bomber_id": 1}])
    s = step(s, [RIGHT, STOP])[0]
    assert list(s.agents[0, :2]) == [1, 2]
    assert bombs(s)[0]["position"] == [1, 3] and bombs(s)[0]["moving_direction"] == RIGHT
    s = run(s, [[STOP, STOP]] * 3)
    assert bombs(s)[0]["position"] == [1, 5] and bombs(s)[0]["moving_direction"] is None
    assert board_text(s)[1] == "..0..o#."


def test_kick_fails_into_wood_and_both_stay():
    rows = ["........", ".0o+....", "........", "........", "........", "........", "......1.", "........"]
    s = make_state(rows, agents={0: {"can_kick": True}}, bombs=[{"position": [1, 2]}])
    s = step(s, [RIGHT, STOP])[0]
    assert list(s.agents[0, :2]) == [1, 1] and bombs(s)[0]["position"] == [1, 2]


def test_bomb_kicked_onto_flames_explodes_that_step():
    rows = ["........", ".0o*....", "........", "........", "........", "........", "......1.", "........"]
    s = make_state(
        rows,
        agents={0: {"can_kick": True}},
        bombs=[{"position": [1, 2], "life": 7}],
        flames=[{"position": [1, 3], "life": 2}],
    )
    s, rewards, done, _ = step(s, [RIGHT, STOP])
    assert bombs(s) == [] and not s.agents[0, 2] and rewards == [-1, 1]  # kicker stood in the blast


def test_moving_bomb_stops_before_a_power_up_and_against_a_standing_agent():
    rows = ["........", ".0.ok...", "........", "...o....", "...1....", "........", "........", "........"]
    s = make_state(
        rows, bombs=[{"position": [1, 3], "moving_direction": RIGHT}, {"position": [3, 3], "moving_direction": DOWN}]
    )
    s = step(s, [STOP, STOP])[0]
    assert [b["position"] for b in bombs(s)] == [[1, 3], [3, 3]]
    assert [b["moving_direction"] for b in bombs(s)] == [None, None]


def test_stale_tally_stops_a_bomb_heading_into_a_contested_cell():
    rows = ["........", "........", "...0.1..", "........", "........", "....o...", "........", "........"]
    s = make_state(rows, bombs=[{"position": [5, 4], "moving_direction": UP, "life": 9}])
    s = run(s, [[STOP, STOP]] * 2)
    assert bombs(s)[0]["position"] == [3, 4]  # rolling freely up to the row below
    s = step(s, [RIGHT, LEFT])[0]  # both agents claim (2, 4) and bounce
    assert board_text(s)[2] == "...0.1.."
    assert bombs(s)[0]["position"] == [3, 4] and bombs(s)[0]["moving_direction"] is None


def test_kick_geometry_reverses_a_bomb_rolling_at_the_kicker():
    rows = ["........", "........", ".0..o...", "........", "........", "........", "......1.", "........"]
    s = make_state(rows, agents={0: {"can_kick": True}}, bombs=[{"position": [2, 4], "moving_direction": LEFT}])
    s = step(s, [STOP, STOP])[0]
    assert bombs(s)[0]["position"] == [2, 3]
    # agent at (2,1) walks right into D=(2,2) while the bomb rolls from B=(2,3) into D:
    # T = D + right = B, so the bomb stays at B and now moves right ("boomerang")
    s = step(s, [RIGHT, STOP])[0]
    assert list(s.agents[0, :2]) == [2, 2]
    assert bombs(s)[0]["position"] == [2, 3] and bombs(s)[0]["moving_direction"] == RIGHT
    s = step(s, [STOP, STOP])[0]
    assert bombs(s)[0]["position"] == [2, 4]


# §6.8 pick-ups, §6.11 ammo ----------------------------------------------------------------


@pytest.mark.parametrize("item, column, value", [("b", 3, 2), ("r", 4, 3), ("k", 5, 1)])
def test_power_up_pick_up(item, column, value):
    rows = list(OPEN)
    rows[1] = ".0" + item + "....."
    s = step(make_state(rows), [RIGHT, STOP])[0]
    assert s.agents[0, column] == value and s.board[1, 2] == 10
    s = step(s, [RIGHT, STOP])[0]
    assert s.board[1, 2] == 0  # the power-up was consumed


def test_power_ups_are_capped_at_10():
    rows = list(OPEN)
    rows[1] = ".0br...."
    s = make_state(rows, agents={0: {"ammo": 10, "blast_strength": 10}})
    s = run(s, [[RIGHT, STOP], [RIGHT, STOP]])
    assert list(s.agents[0, 3:5]) == [10, 10]


def test_ammo_returns_when_the_bomb_explodes_even_to_a_dead_owner():
    rows = list(OPEN)
    s = make_state(
        rows, agents={0: {"ammo": 0, "is_alive": False, "position": [0, 0]}}, bombs=[{"position": [4, 4], "life": 1}]
    )
    s.board[1, 1] = 0
    s = step(s, [STOP, STOP])[0]
    assert s.agents[0, 3] == 1


def test_new_bomb_can_be_laid_the_step_after_the_refund():
    s = make_state(OPEN, agents={0: {"ammo": 0, "position": [1, 1]}}, bombs=[{"position": [5, 1], "life": 1}])
    s = step(s, [BOMB, STOP])[0]
    assert bombs(s) == [] and s.agents[0, 3] == 1  # the Bomb action came before the refund
    s = step(s, [BOMB, STOP])[0]
    assert len(bombs(s)) == 1 and s.agents[0, 3] == 0


# §6.13 rewards and the step limit ---------------------------------------------------------


def _blast_both(step_count):
    rows = ["........", "........", "...01...", "........", "........", "........", "........", "........"]
    return make_state(rows, bombs=[{"position": [2, 3], "life": 1}], step_count=step_count, agents={0: {"ammo": 0}})


@pytest.mark.parametrize(
    "case, expected_rewards, expected_done, expected_result",
    [
        ("both_alive", [0, 0], False, Result.Incomplete),
        ("agent1_dies", [1, -1], True, Result.Win),
        ("agent0_dies", [-1, 1], True, Result.Win),
        ("double_death", [0, 0], True, Result.Tie),
        ("double_death_at_800", [-1, -1], True, Result.Tie),
        ("both_alive_at_800", [-1, -1], True, Result.Tie),
        ("agent0_survives_800", [1, -1], True, Result.Win),
    ],
)
def test_reward_table(case, expected_rewards, expected_done, expected_result):
    if case == "both_alive":
        s, joint = make_state(OPEN, step_count=10), [STOP, STOP]
    elif case == "double_death":
        s, joint = _blast_both(10), [STOP, STOP]
    elif case == "double_death_at_800":
        s, joint = _blast_both(799), [STOP, STOP]
    elif case == "both_alive_at_800":
        s, joint = make_state(OPEN, step_count=799), [STOP, STOP]
    else:
        rows = ["........", "........", "...0.1..", "........", "........", "........", "........", "........"]
        victim = 1 if case in ("agent1_dies", "agent0_survives_800") else 0
        pos = [2, 5] if victim == 1 else [2, 3]
        s = make_state(
            rows,
            bombs=[{"position": pos, "life": 1, "bomber_id": victim}],
            step_count=799 if case == "agent0_survives_800" else 10,
            agents={victim: {"ammo": 0}},
        )
        joint = [STOP, STOP]
    s, rewards, done, info = step(s, joint)
    assert rewards == expected_rewards and done == expected_done and info["result"] == expected_result
    if expected_result == Result.Win:
        assert info["winners"] == [rewards.index(1)]
    else:
        assert "winners" not in info


def test_800_step_limit_ends_the_game():
    s = make_state(OPEN, step_count=798)
    s, rewards, done, _ = step(s, [STOP, STOP])
    assert not done and s.step_count == 799
    s, rewards, done, _ = step(s, [STOP, STOP])
    assert done and s.step_count == 800 and rewards == [-1, -1]


def test_step_is_pure():
    s = make_state(OPEN)
    before = state_to_json(s)
    step(s, [BOMB, LEFT])
    assert state_to_json(s) == before
