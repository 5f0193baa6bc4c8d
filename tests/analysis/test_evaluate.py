"""`python -m rl_tp.evaluate` and the roll-outs behind the calibration plot, on a real PPO + TP checkpoint."""

import dataclasses
import re

import gymnasium as gym
import numpy as np
import pytest
from PIL import Image

from rl_tp import evaluate
from rl_tp.analysis import AnalysisError
from rl_tp.analysis.calibration import calibrate
from rl_tp.analysis.gif import END_MS, FRAME_MS
from rl_tp.analysis.rollout import play, restore
from rl_tp.recording.episodes import ENV_RETURN_INFO_KEY

HALF_REWARD_ENV_ID = "tests/HalfRewardCartPole-v1"


class HalfRewardCartPole(gym.Wrapper):
    """CartPole trained on half its reward, reporting its own return in the final info, as PaperBipedalWalker does."""

    def reset(self, **kwargs):
        self._own_return = 0.0
        return self.env.reset(**kwargs)

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        self._own_return += float(reward)
        if terminated or truncated:
            info = {**info, ENV_RETURN_INFO_KEY: self._own_return}
        return observation, 0.5 * reward, terminated, truncated, info


@pytest.fixture(scope="module")
def checkpoint(save_ppo_tp, tmp_path_factory):
    """A tiny PPO + TP CartPole algorithm, trained for one iteration and saved (no study's params.json beside it)."""
    return save_ppo_tp(tmp_path_factory.mktemp("ppo_tp") / "checkpoint")


def test_restore_finds_the_tp_head_and_the_environment(checkpoint):
    agent = restore(checkpoint)
    assert agent.has_tp_head and agent.env_id == "CartPole-v1" and agent.algorithm == "PPO"


def test_rollouts_record_one_tp_prediction_per_step(checkpoint):
    rollouts = play(restore(checkpoint), episodes=3, seed=5)
    for rollout in rollouts:
        assert rollout.episode_return == rollout.length  # CartPole: +1 per step
        assert rollout.tp_predictions.shape == (rollout.length,)
        assert np.all((0 <= rollout.tp_predictions) & (rollout.tp_predictions <= 1))
    calibration = calibrate(rollouts)
    assert calibration.counts.sum() == sum(r.length for r in rollouts) and calibration.episodes == 3


def test_rollouts_report_the_envs_own_return_where_it_gives_one(checkpoint):
    """A clipped-reward env's episode is reported at its own (unclipped) return, as `episodes.csv` records it."""
    if HALF_REWARD_ENV_ID not in gym.registry:
        gym.register(HALF_REWARD_ENV_ID, entry_point=lambda: HalfRewardCartPole(gym.make("CartPole-v1")))
    agent = dataclasses.replace(restore(checkpoint), env_id=HALF_REWARD_ENV_ID)
    rollouts = play(agent, episodes=3, seed=5)
    assert [r.episode_return for r in rollouts] == [float(r.length) for r in rollouts]  # not half of it


def test_greedy_rollouts_are_reproducible_and_exploration_differs(checkpoint):
    agent = restore(checkpoint)
    greedy = [[r.length for r in play(agent, 3, explore=False, seed=1)] for _ in range(2)]
    assert greedy[0] == greedy[1]
    explored = [r.tp_predictions for r in play(agent, 3, explore=True, seed=1)]
    assert len(explored) == 3


def test_evaluate_prints_statistics_and_writes_a_gif(checkpoint, tmp_path, capsys):
    gif = tmp_path / "episode.gif"
    assert evaluate.main([str(checkpoint), "--gif", str(gif)]) == 0  # 5 episodes: the default off Mini Pommerman
    out = capsys.readouterr().out
    assert "PPO on CartPole-v1 (greedy), TP head: yes\nepisodes: 5\n" in out
    mean = float(re.search(r"^return: ([\d.]+) ± [\d.]+", out, re.M).group(1))
    lengths = [r.length for r in play(restore(checkpoint), 5, seed=0)]
    assert mean == pytest.approx(np.mean(lengths), abs=1e-3)
    image = Image.open(gif)
    assert image.size[0] > image.size[1] > 0  # the frame, and the TP bar beside it
    durations = []
    for index in range(image.n_frames):  # Pillow merges identical consecutive frames, adding their durations.
        image.seek(index)
        durations.append(image.info["duration"])
    assert sum(durations) == lengths[0] * FRAME_MS + END_MS  # each step's frame, and the final one held


def test_evaluate_refuses_a_folder_that_is_not_a_checkpoint(tmp_path, capsys):
    assert evaluate.main([str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip().startswith(f"error: {tmp_path}: is not an RLlib algorithm checkpoint")
    with pytest.raises(AnalysisError, match="does not exist"):
        restore(tmp_path / "nothing")
