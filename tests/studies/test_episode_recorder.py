"""`EpisodeRecorder` on a real A3C: episodes wait for a step count, the first throughput, the env's own return."""

import pytest

from rl_tp.algorithms import A3CConfig
from rl_tp.recording.episodes import EPISODES_KEY, THROUGHPUT_KEY, EpisodeRecorder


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


def test_throughput_of_the_first_result_after_a_start_is_its_own_iteration(algo):
    recorder = EpisodeRecorder()
    no_count = {"env_runners": {}}
    recorder.on_train_result(algorithm=algo, result=no_count)
    assert no_count[THROUGHPUT_KEY] != no_count[THROUGHPUT_KEY]  # NaN: nothing to measure yet
    # A resumed trial's first result: lifetime steps restored from the checkpoint, no earlier mark.
    first = {
        "env_runners": {"num_env_steps_sampled_lifetime": 10_000, "num_env_steps_sampled": 400},
        "time_this_iter_s": 2.0,
    }
    recorder.on_train_result(algorithm=algo, result=first)
    assert first[THROUGHPUT_KEY] == pytest.approx(200.0)
    # Later results measure between step counts (here: 500 more steps, in a positive time).
    later = {
        "env_runners": {"num_env_steps_sampled_lifetime": 10_500, "num_env_steps_sampled": 500},
        "time_this_iter_s": 1.0,
    }
    recorder.on_train_result(algorithm=algo, result=later)
    assert later[THROUGHPUT_KEY] > 0 and later[THROUGHPUT_KEY] != pytest.approx(500.0)


def test_a_clipped_reward_env_is_recorded_with_its_own_unclipped_return():
    """PaperBipedalWalker trains on rewards clipped to [-1, 1]; `episodes.csv` must keep the env's own return.

    The study's untrained walker (`paper_bipedal`, its Gaussian) falls within about a hundred steps: the
    fall's -100 is -1 once clipped, so its recorded return lies about 99 below the clipped sum.
    """
    import pytest

    from rl_tp.algorithms.a3c.env_runner import A3CEnvRunner
    from rl_tp.models import apply_network_preset
    from rl_tp.recording.episodes import BUFFER_ATTR

    clipped_sums = []

    def clipped_sum(*, episode, prev_episode_chunks=None, **kwargs) -> None:
        clipped_sums.append(sum(chunk.get_return() for chunk in [*(prev_episode_chunks or []), episode]))

    config = apply_network_preset(
        A3CConfig()
        .environment("rl_tp/PaperBipedalWalker-v0", env_config={"reward_clip": 1.0})
        .env_runners(num_envs_per_env_runner=2)
        .rl_module(model_config={"box_policy": "softplus_variance"})
        .callbacks([EpisodeRecorder], on_episode_end=clipped_sum),
        "paper_bipedal",
    )
    worker = A3CEnvRunner(config=config, worker_index=1, num_workers=1)
    for _ in range(1000):  # rollouts of 40 env steps; some untrained walkers stand until the 1,600-step limit
        worker.sample_rollout()
        if any(record.length < 1600 for record in getattr(worker, BUFFER_ATTR, [])):
            break
    records = getattr(worker, BUFFER_ATTR)
    assert len(records) == len(clipped_sums)
    falls = [(r, c) for r, c in zip(records, clipped_sums, strict=True) if r.length < 1600]
    assert falls, [(r.length, r.episode_return) for r in records]
    for record, clipped in falls:
        assert clipped - record.episode_return == pytest.approx(99, abs=1.0)  # -100 recorded, -1 trained on
