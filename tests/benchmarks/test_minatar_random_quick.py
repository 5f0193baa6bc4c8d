"""`benchmarks/minatar_random.py`: random play's mean return per MinAtar game, one JSON row each, seeded."""

import argparse
import importlib.util
import re
import sys

from tests.benchmark_runs import BENCHMARKS, run_quick

sys.path.insert(0, str(BENCHMARKS))  # The script imports benchlib as its neighbour.
_spec = importlib.util.spec_from_file_location("minatar_random", BENCHMARKS / "minatar_random.py")
minatar_random = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(minatar_random)

GAMES = ["breakout", "asterix", "freeway", "seaquest", "space_invaders"]


def test_quick_random_play_prints_one_row_per_game():
    out, records = run_quick("minatar_random.py", "--label", "quick", timeout=300)
    assert [r["config"]["game"] for r in records] == GAMES
    for record in records:
        assert record["benchmark"] == "minatar_random"
        assert set(record) == {"benchmark", "config", "figures", "machine", "versions", "commit", "label"}
        assert re.match(r"^[0-9a-f]{40}(\+dirty)?$", record["commit"]) and record["label"] == "quick"
        config, figures = record["config"], record["figures"]
        # The env and config the study files train on, which learning.py --random-scores matches by.
        assert config["env_id"] == "rl_tp/MinAtar-v0"
        assert config["env_config"] == {"game": config["game"], "max_episode_steps": 10_000}
        assert config["seed"] == 0 and config["stopped"] == "fixed: 5 episodes"
        assert figures["episodes"] == 5 and figures["env_steps"] == round(5 * figures["length_mean"])
        assert figures["return_min"] <= figures["return_mean"] <= figures["return_max"]
        assert figures["return_min"] >= 0  # MinAtar pays no negative reward.
    assert {"python", "numpy", "gymnasium", "MinAtar"} <= set(records[0]["versions"])
    assert "SE/mean" in out  # The table follows the JSON.


def options(**overrides) -> argparse.Namespace:
    defaults = {"episodes": None, "min_episodes": 100, "max_episodes": 20_000, "max_steps": 2_000_000}
    return argparse.Namespace(**{**defaults, "relative_se": 0.05, **overrides})


def test_a_seed_gives_the_same_episodes_and_another_seed_others():
    first = minatar_random.play_game("space_invaders", 3, options(episodes=20))
    assert minatar_random.play_game("space_invaders", 3, options(episodes=20)) == first
    assert minatar_random.play_game("space_invaders", 4, options(episodes=20)) != first
    assert first[2] == "fixed: 20 episodes" and len(first[0]) == len(first[1]) == 20


def test_play_stops_at_the_standard_error_rule_or_at_a_cap():
    returns, lengths, stopped = minatar_random.play_game("breakout", 0, options())
    assert stopped == "standard error below 5% of the mean"
    assert minatar_random.relative_se(returns) < 0.05 and (len(returns) - 100) % 100 == 0
    # The rule is checked every 100 episodes only, so one check earlier it did not hold yet.
    assert len(returns) == 100 or minatar_random.relative_se(returns[:-100]) >= 0.05
    _, _, stopped = minatar_random.play_game("breakout", 0, options(relative_se=0.001, max_episodes=150))
    assert stopped == "cap: 150 episodes"
    returns, lengths, stopped = minatar_random.play_game("freeway", 0, options(max_steps=5_000))
    assert stopped == "cap: 5000 env steps" and sum(lengths) >= 5_000 > sum(lengths[:-1])


def test_the_relative_standard_error_is_undefined_without_a_mean():
    assert minatar_random.relative_se([1.0]) is None
    assert minatar_random.relative_se([0.0, 0.0, 0.0]) is None
    assert minatar_random.relative_se([1.0, 3.0]) == 0.5  # std sqrt(2), / sqrt(2) = 1, over the mean 2.
