"""JSON round trip of states and exact replay of saved games."""

import json
from pathlib import Path

import pytest

from rl_tp.envs.pommerman import (
    RuleBasedAgent,
    load_game,
    play_game,
    reset,
    save_game,
    state_from_json,
    state_to_json,
    step,
)
from rl_tp.envs.pommerman.jsonio import STATE_KEYS, first_divergence

DATA = Path(__file__).parent / "data"
SAVED = sorted(DATA.glob("game_*.json"))


def test_state_json_has_exactly_the_documented_keys():
    s = reset(3)
    s, *_ = step(s, [5, 4])
    d = state_to_json(s)
    assert tuple(d) == STATE_KEYS
    assert len(d["board"]) == 8 and all(len(r) == 8 for r in d["board"])
    assert list(d["agents"][0]) == ["agent_id", "position", "is_alive", "ammo", "blast_strength", "can_kick"]
    assert list(d["bombs"][0]) == ["position", "bomber_id", "life", "blast_strength", "moving_direction"]
    assert d["bombs"][0]["moving_direction"] is None
    assert d["items"] == sorted(d["items"]) and all(code in (6, 7, 8) for _, code in d["items"])
    json.dumps(d)  # plain JSON types only


def test_round_trip_through_json_text_preserves_every_state():
    states, _, _ = play_game([RuleBasedAgent(), RuleBasedAgent()], seed=10)
    for s in states[::7]:
        d = state_to_json(s)
        back = state_from_json(json.loads(json.dumps(d)))
        assert back == s and state_to_json(back) == d


def test_malformed_state_dict_raises():
    d = state_to_json(reset(0))
    del d["items"]
    with pytest.raises(ValueError, match="keys"):
        state_from_json(d)


@pytest.mark.parametrize("path", SAVED, ids=[p.stem for p in SAVED])
def test_saved_games_replay_exactly(path):
    states, actions = load_game(path)
    assert len(states) == len(actions) + 1 > 100
    assert first_divergence(states, actions) is None
    _, _, done, _ = step(states[-2], actions[-1])
    assert done


def test_a_tampered_game_is_detected():
    states, actions = load_game(SAVED[0])
    states[21].agents[1, 3] += 1  # one extra bomb in hand
    assert first_divergence(states, actions) == 21


def test_save_and_load_round_trip(tmp_path):
    states, actions, _ = play_game([RuleBasedAgent(), RuleBasedAgent()], seed=4)
    save_game(tmp_path / "g.json", states, actions)
    loaded, loaded_actions = load_game(tmp_path / "g.json")
    assert loaded == states and loaded_actions == actions


def test_saved_games_were_made_by_play_game_with_their_seed():
    # game_seed<S>_*.json = play_game([RuleBasedAgent(), RuleBasedAgent()], seed=S)
    for path in SAVED:
        seed = int(path.stem.split("_")[1].removeprefix("seed"))
        states, actions = load_game(path)
        fresh_states, fresh_actions, _ = play_game([RuleBasedAgent(), RuleBasedAgent()], seed=seed)
        assert fresh_actions == actions and fresh_states == states
