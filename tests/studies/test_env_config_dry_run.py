"""`--dry-run` makes each trial's environment once, so a bad `env.config` is refused before a trial starts.

Each refusal is the study's one-line error (`error: FILE: env.config.KEY (line N): ...; allowed:
...`), exit 2, no Ray; the key is the one the environment refused, its line that of the study
file (`tiny_study` writes `env.config` on line 5).
"""

import json
import subprocess
import sys

import gymnasium as gym
import pytest

from rl_tp.tune import main
from tests.studies.test_bad_input import refused, write
from tests.study_files import REPO, tiny_study
from tests.timescale import scaled

MINATAR = "rl_tp/MinAtar-v0"
POMMERMAN = "rl_tp/MiniPommerman-v0"


@pytest.mark.parametrize(
    ("env_id", "env_config", "key", "message", "allowed"),
    [
        (
            MINATAR,
            {"game": "pong"},
            "env.config.game",
            f"{MINATAR} refuses it: unknown MinAtar game 'pong'",
            "breakout, asterix, freeway, seaquest, space_invaders",
        ),
        (
            POMMERMAN,
            {"opponent": "static", "board_size": 20},
            "env.config.board_size",
            f"{POMMERMAN} refuses board_size 20",
            "an int in 5..16",
        ),
        (
            POMMERMAN,
            {"opponent": "smart"},
            "env.config.opponent",
            f"{POMMERMAN} refuses opponent 'smart'",
            "random, rule_based, static",
        ),
    ],
    ids=["minatar_game", "pommerman_board_size", "pommerman_opponent"],
)
def test_a_value_the_environment_refuses(tmp_path, capsys, env_id, env_config, key, message, allowed):
    study = write(tmp_path, tiny_study(env_id=env_id, env_config=env_config))
    error = refused(capsys, [str(study), "--dry-run"])
    assert (error["key"], error["line"]) == (key, "5")
    assert error["message"] == message
    assert error["allowed"] == allowed


def test_every_value_of_a_swept_env_setting_is_checked(tmp_path, capsys):
    study = write(tmp_path, tiny_study(env_id=MINATAR, env_config="{game: {grid_search: [breakout, freeway, pongg]}}"))
    error = refused(capsys, [str(study), "--dry-run"])
    assert (error["key"], error["line"]) == ("env.config.game", "5")
    assert "unknown MinAtar game 'pongg'" in error["message"]


def test_walls_that_do_not_fit_the_board_blame_the_key_that_shrank_it(tmp_path, capsys):
    # 16 rigid + 16 wood walls (the defaults) fit an 8x8 board, not a 6x6 one.
    study = write(tmp_path, tiny_study(env_id=POMMERMAN, env_config={"board_size": 6}))
    error = refused(capsys, [str(study), "--dry-run"])
    assert error["key"] == "env.config.board_size"
    assert error["message"] == f"{POMMERMAN} refuses num_rigid + num_wood 32"
    assert error["allowed"] == "<= 22 on a 6x6 board"


def test_an_unknown_opponent_from_set_names_the_set(tmp_path, capsys):
    study = write(tmp_path, tiny_study(env_id=POMMERMAN, env_config={"opponent": "static"}))
    error = refused(capsys, [str(study), "--dry-run", "--set", "env.config.opponent=smart"])
    assert error["key"] == "env.config.opponent (from --set)"
    assert error["allowed"] == "random, rule_based, static"


def test_an_env_config_key_the_env_does_not_take_suggests_the_closest(tmp_path, capsys):
    study = write(tmp_path, tiny_study(env_id=POMMERMAN, env_config={"oponent": "static"}))
    error = refused(capsys, [str(study), "--dry-run"])
    assert (error["key"], error["line"]) == ("env.config.oponent", "5")
    assert error["message"] == f"unknown key 'oponent' for {POMMERMAN} (did you mean 'opponent'?)"
    assert error["allowed"] == (
        "opponent, start_corners, board_size, num_rigid, num_wood, num_items, render_mode, max_episode_steps"
    )


def test_a_valid_env_config_passes_and_only_the_named_envs_are_imported(tmp_path):
    """In a fresh process: a CartPole study loads neither simulator; a Pommerman study loads only its own."""
    cartpole = write(tmp_path, tiny_study(), "cartpole.yaml")
    pommerman = write(
        tmp_path,
        tiny_study(
            env_id=POMMERMAN,
            env_config={"opponent": "static", "board_size": 6, "num_rigid": 4, "num_wood": 4, "num_items": 2},
        ),
        "pommerman.yaml",
    )
    script = (
        "import json, sys\n"
        "from rl_tp.tune import main\n"
        "loaded = lambda: [m for m in ('rl_tp.envs.minatar', 'rl_tp.envs.pommerman') if m in sys.modules]\n"
        f"statuses = [main([{str(cartpole)!r}, '--dry-run'])]\n"
        "after_cartpole = loaded()\n"
        f"statuses.append(main([{str(pommerman)!r}, '--dry-run']))\n"
        "print(json.dumps([statuses, after_cartpole, loaded()]))\n"
    )
    run = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=scaled(300))
    assert run.returncode == 0, run.stderr[-3000:]
    statuses, after_cartpole, after_pommerman = json.loads(run.stdout.strip().splitlines()[-1])
    assert statuses == [0, 0]
    assert after_cartpole == [] and after_pommerman == ["rl_tp.envs.pommerman"]
    assert run.stdout.count("4 trials") == 2


def test_an_env_the_study_asks_for_is_made_once_per_distinct_config(tmp_path, capsys, monkeypatch):
    made = []
    real_make = gym.make
    monkeypatch.setattr(
        gym, "make", lambda env_id, **kwargs: made.append((env_id, kwargs)) or real_make(env_id, **kwargs)
    )
    study = write(tmp_path, tiny_study(env_id=MINATAR, env_config="{game: {grid_search: [breakout, freeway]}}"))
    assert main([str(study), "--dry-run"]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "8 trials"  # 2 games x 2 coefficients x 2 seeds
    assert sorted(kwargs["game"] for env_id, kwargs in made if env_id == MINATAR) == ["breakout", "freeway"]


class PickyEnv(gym.Env):
    """An env whose refusal follows none of the shapes the shipped envs use."""

    observation_space = gym.spaces.Discrete(2)
    action_space = gym.spaces.Discrete(2)

    def __init__(self, weather: str = "good", mood: str = "calm") -> None:
        if weather != "good":
            raise RuntimeError(f"cannot play in {weather} weather")


def test_any_other_refusal_is_quoted_with_the_settings_the_env_takes(tmp_path, capsys):
    gym.register("tests/Picky-v0", entry_point=PickyEnv)
    try:
        study = write(tmp_path, tiny_study(env_id="tests/Picky-v0", env_config={"mood": "calm", "weather": "rainy"}))
        error = refused(capsys, [str(study), "--dry-run"])
    finally:
        del gym.registry["tests/Picky-v0"]
    assert (error["key"], error["line"]) == ("env.config.weather", "5")
    assert error["message"] == "tests/Picky-v0 refuses it: cannot play in rainy weather"
    assert error["allowed"] == "the settings tests/Picky-v0 accepts: weather, mood, max_episode_steps"
