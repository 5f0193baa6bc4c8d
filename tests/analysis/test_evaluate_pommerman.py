"""`rl-tp evaluate` on a real checkpoint of a tiny A3C-TP Mini Pommerman study run by the project's runner.

The study trains against the Static opponent on a 6x6 board for a few iterations (a checkpoint every
iteration); the agent is then evaluated against Static and the rule-based opponent, greedily and
sampling, with the rates printed and written as JSON, and its first game drawn as a GIF whose bar
must show the TP head's prediction at every step.
"""

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from rl_tp import evaluate
from rl_tp.analysis import AnalysisError
from rl_tp.analysis.evaluation import default_episodes, default_record_path, with_opponent
from rl_tp.analysis.gif import (
    BAR_MARGIN,
    BAR_TOP,
    BAR_WIDTH,
    CAPTION_HEIGHT,
    END_MS,
    FRAME_MS,
    TP_RGB,
    bar_rows,
    write_gif,
)
from rl_tp.analysis.rollout import Agent, EpisodeRollout, play, restore
from rl_tp.analysis.study import latest_checkpoint
from rl_tp.recording.code_record import rl_tp_commit
from tests.conftest import POMMERMAN_ENV_CONFIG as ENV_CONFIG
from tests.study_files import trial_dirs

GAMES = 4
"""Games per setting: enough for rates that are multiples of 1/4, few because a game runs up to 800 steps."""
RATES = re.compile(r"^win rate: ([\d.]+), loss rate: ([\d.]+), tie rate: ([\d.]+)$", re.M)


@pytest.fixture(scope="module")
def study(pommerman_study) -> Path:
    """The suite's A3C-TP Mini Pommerman study (tests/conftest.py): 3 iterations, a checkpoint each."""
    run, study_dir = pommerman_study
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return study_dir


@pytest.fixture(scope="module")
def checkpoint(study) -> Path:
    (trial,) = trial_dirs(study)
    found = latest_checkpoint(trial)
    assert found is not None and found.name == "checkpoint_000002", sorted(p.name for p in trial.iterdir())
    return found


def gif_frames(path: Path) -> list[tuple[np.ndarray, int]]:
    """Each stored frame of a GIF as RGB pixels, with its duration (Pillow merges identical consecutive frames)."""
    image = Image.open(path)
    assert image.format == "GIF" and image.is_animated
    frames = []
    for index in range(image.n_frames):
        image.seek(index)
        frames.append((np.asarray(image.convert("RGB")).astype(int), image.info["duration"]))
    return frames


def filled_rows(pixels: np.ndarray) -> int:
    """The rows of the TP bar painted in the TP colour, read in the middle column of the bar."""
    frame_height = pixels.shape[0] - CAPTION_HEIGHT
    column = pixels[BAR_TOP : frame_height - BAR_MARGIN, pixels.shape[1] - BAR_WIDTH // 2]
    return int((np.abs(column - np.array(TP_RGB)).sum(axis=1) < 30).sum())


def test_evaluate_against_both_opponents_greedy_and_sampled(study, checkpoint, monkeypatch, capsys):
    monkeypatch.chdir(study.parent)  # every path relative, as a user types them
    argv = [
        study.name,
        "--episodes",
        str(GAMES),
        "--opponent",
        "static",
        "rule_based",
        "--mode",
        "greedy",
        "sampled",
        "--out",
        "eval/pommerman.json",
        "--gif",
        "eval/agent.gif",
    ]
    assert evaluate.main(argv) == 0
    out = capsys.readouterr().out
    assert f"checkpoint: {checkpoint}" in out
    headers = re.findall(r"^A3C on rl_tp/MiniPommerman-v0 vs (\w+) \((\w+)\), TP head: yes$", out, re.M)
    settings = [("static", "greedy"), ("static", "sampled"), ("rule_based", "greedy"), ("rule_based", "sampled")]
    assert headers == settings
    assert re.findall(r"^episodes: (\d+)$", out, re.M) == [str(GAMES)] * 4
    printed = [tuple(map(float, rates)) for rates in RATES.findall(out)]
    assert len(printed) == 4
    for rates in printed:
        assert all(0.0 <= rate <= 1.0 for rate in rates) and sum(rates) == pytest.approx(
            1.0, abs=0.015
        )  # each rounded to 2 places

    record = json.loads((study.parent / "eval" / "pommerman.json").read_text())
    assert record["checkpoint"] == str(checkpoint) and record["algorithm"] == "A3C" and record["tp_head"] is True
    assert record["commit"] == rl_tp_commit()  # the code that played the games
    assert record["env"] == "rl_tp/MiniPommerman-v0" and record["env_config"] == ENV_CONFIG  # what it trained on
    assert record["seed"] == 0 and [(s["opponent"], s["mode"]) for s in record["settings"]] == settings
    for setting, rates in zip(record["settings"], printed, strict=True):
        assert setting["episodes"] == GAMES
        exact = (setting["win_rate"], setting["loss_rate"], setting["tie_rate"])
        assert all(0.0 <= rate <= 1.0 and rate * GAMES == round(rate * GAMES) for rate in exact)
        assert sum(exact) == pytest.approx(1.0) and rates == tuple(round(rate, 2) for rate in exact)
        assert setting["return_min"] <= setting["return_mean"] <= setting["return_max"] and setting["length_min"] >= 1
    assert (
        f"wrote {study.parent / 'eval' / 'pommerman.json'}" in out
        and f"wrote {study.parent / 'eval' / 'agent.gif'}" in out
    )


def test_the_gif_shows_the_first_game_with_its_tp_prediction_as_the_bar(study, checkpoint, tmp_path, capsys):
    gif = tmp_path / "agent.gif"
    assert (
        evaluate.main(
            [
                str(checkpoint),
                "--episodes",
                "2",
                "--opponent",
                "rule_based",
                "--gif",
                str(gif),
                "--out",
                str(tmp_path / "e.json"),
            ]
        )
        == 0
    )
    capsys.readouterr()
    game = play(with_opponent(restore(checkpoint), "rule_based"), 1, seed=0, record_first=True)[
        0
    ]  # the same game again
    assert len(game.frames) == game.length + 1 and game.tp_predictions.shape == (game.length,)
    frames = gif_frames(gif)
    assert len(frames) > 1
    assert sum(duration for _, duration in frames) == game.length * FRAME_MS + END_MS
    step = 0
    for pixels, duration in frames:
        board_height = pixels.shape[0] - CAPTION_HEIGHT
        prediction = game.tp_predictions[min(step, game.length - 1)]  # the final frame keeps the last step's bar
        assert filled_rows(pixels) == bar_rows(prediction, board_height), (step, prediction)
        step += duration // FRAME_MS if duration != END_MS else 1
    assert step == game.length + 1


def test_defaults_the_trained_opponent_200_games_greedy_and_the_json_beside_the_checkpoint(checkpoint, capsys):
    # 200 games is the default on Mini Pommerman (5 episodes elsewhere); GAMES are played here, the
    # rest of the defaults as a user gets them (the opponent it trained against, greedy, the JSON path).
    assert default_episodes(restore(checkpoint)) == 200
    assert evaluate.build_parser().parse_args([str(checkpoint)]).episodes is None  # resolved per env
    assert evaluate.main([str(checkpoint), "--episodes", str(GAMES)]) == 0
    out = capsys.readouterr().out
    assert f"A3C on rl_tp/MiniPommerman-v0 vs static (greedy), TP head: yes\nepisodes: {GAMES}\n" in out
    record = json.loads(default_record_path(checkpoint).read_text())
    assert default_record_path(checkpoint) == checkpoint.parent / "evaluation_checkpoint_000002.json"
    assert [(s["opponent"], s["mode"], s["episodes"]) for s in record["settings"]] == [("static", "greedy", GAMES)]
    assert latest_checkpoint(checkpoint.parent) == checkpoint  # the record is not taken for a checkpoint


@pytest.mark.parametrize(
    "argv, error",
    [
        (["--opponent", "nobody"], "error: --opponent: unknown opponent 'nobody'; allowed: random, rule_based, static"),
        (["--mode", "best"], "error: --mode: unknown mode 'best'; allowed: greedy, sampled"),
        (["--episodes", "0"], "error: --episodes: must be >= 1, got 0"),
    ],
)
def test_bad_options_are_one_line_before_any_game(checkpoint, tmp_path, capsys, argv, error):
    assert evaluate.main([str(checkpoint), *argv, "--out", str(tmp_path / "e.json")]) == 2
    assert capsys.readouterr().err == error + "\n"
    assert not (tmp_path / "e.json").exists()


def test_only_pommerman_has_opponents():
    agent = Agent(module=None, env_id="CartPole-v1", env_config={}, algorithm="PPO", has_tp_head=True)
    with pytest.raises(
        AnalysisError,
        match=r"^--opponent: only Mini Pommerman \(rl_tp/MiniPommerman-v0\) has opponents; "
        r"this checkpoint plays CartPole-v1$",
    ):
        with_opponent(agent, "static")


def test_a_study_checkpoint_restores_when_its_pickled_algorithm_class_does_not(checkpoint, tmp_path):
    """Ray pickles the algorithm class with the project's methods by name: a renamed method breaks the
    pickle, not params.json."""
    copy = tmp_path / "trial" / checkpoint.name
    shutil.copytree(checkpoint, copy)
    (copy / "class_and_ctor_args.pkl").write_bytes(b"not a pickle")
    with pytest.raises(AnalysisError, match="its algorithm config cannot be read"):
        restore(copy)
    shutil.copy(checkpoint.parent / "params.json", copy.parent / "params.json")
    agent = restore(copy)
    assert (agent.algorithm, agent.env_id, agent.env_config, agent.has_tp_head) == (
        "A3C",
        "rl_tp/MiniPommerman-v0",
        ENV_CONFIG,
        True,
    )


def test_the_bar_is_the_prediction_from_empty_to_full(tmp_path):
    frames = [np.full((40, 40, 3), 200, np.uint8)] * 4
    rollout = EpisodeRollout(0.0, 3, np.array([0.0, 0.5, 1.0]), {}, frames)
    pixels = gif_frames(write_gif(rollout, tmp_path / "bar.gif"))
    height = pixels[0][0].shape[0] - CAPTION_HEIGHT
    assert [filled_rows(p) for p, _ in pixels] == [
        0,
        bar_rows(0.5, height),
        bar_rows(1.0, height),
        bar_rows(1.0, height),
    ]
    assert bar_rows(1.0, height) == height - BAR_MARGIN - BAR_TOP and [d for _, d in pixels] == [FRAME_MS] * 3 + [
        END_MS
    ]
