"""`EpisodeRecorder` on a real A3C: episodes that arrive before any step count wait for one."""

import pytest

from rl_tp.algorithms import A3CConfig
from rl_tp.experiment.episodes import EPISODES_KEY, EpisodeRecorder


@pytest.fixture
def algo(ray_session):
    config = A3CConfig().environment("CartPole-v1").env_runners(num_env_runners=1).callbacks([EpisodeRecorder])
    algo = config.build_algo()
    yield algo
    algo.stop()


def test_episodes_wait_for_a_result_that_carries_the_step_count(algo):
    runners = algo.env_runner_group
    # Complete some episodes on the EnvRunner, as its sampling loop does between two results.
    runners.foreach_env_runner(lambda er: er.sample(num_timesteps=300), local_env_runner=False)
    recorder = EpisodeRecorder()
    early = {"env_runners": {}}  # An iteration that ended before the EnvRunner's metrics arrived.
    recorder.on_train_result(algorithm=algo, result=early)
    assert early[EPISODES_KEY] == []
    runners.foreach_env_runner(lambda er: er.sample(num_timesteps=300), local_env_runner=False)
    later = {"env_runners": {"num_env_steps_sampled_lifetime": 600}}
    recorder.on_train_result(algorithm=algo, result=later)
    episodes = later[EPISODES_KEY]
    # Every CartPole episode of both samples (returns equal lengths), each once: of the 600 steps,
    # all but the one episode still running (random CartPole episodes last well under 200 steps).
    assert all(ret == length and outcome == "" for ret, length, outcome in episodes)  # CartPole says nobody won
    assert 400 <= sum(episode.length for episode in episodes) <= 600
    nothing_new = {"env_runners": {"num_env_steps_sampled_lifetime": 600}}
    recorder.on_train_result(algorithm=algo, result=nothing_new)
    assert nothing_new[EPISODES_KEY] == []
