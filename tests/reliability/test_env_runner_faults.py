"""An EnvRunner process dies mid-training (A3C-TP and IMPALA-TP, 2 workers each).

The process is found with a remote call returning `os.getpid()` and killed
with SIGKILL, not an actor-level kill. The configs are built the way the study
runner builds them (fault tolerance and the episode recorder on).
"""

import os
import signal
from pathlib import Path

import numpy as np
import pytest
from ray.rllib.algorithms.impala import IMPALAConfig

import rl_tp
from rl_tp.algorithms import A3CConfig
from rl_tp.recording.episodes import EPISODES_KEY, EpisodeRecorder
from rl_tp.study.build import build_algorithm_config
from rl_tp.study.load import load_study_file
from rl_tp.study.trials import expand_trials
from tests.waiting import metric, train_until

REPO = Path(__file__).resolve().parents[2]


def study_like(config):
    """What the study runner adds to every trial (see `build_algorithm_config`)."""
    config.fault_tolerance(restart_failed_env_runners=True)
    config.callbacks([EpisodeRecorder])
    return rl_tp.with_terminal_prediction(config, tp_coeff=0.5)


def two_cartpole_workers(config):
    """The small CartPole run both tests kill a worker of: 2 EnvRunners, a 16-unit net, 1 s iterations, seed 0."""
    return study_like(
        config.environment("CartPole-v1")
        .env_runners(num_env_runners=2)
        .rl_module(model_config={"fcnet_hiddens": [16]})
        .reporting(min_time_s_per_iteration=1)
        .debugging(seed=0)
    )


def pids(algo):
    return dict(
        algo.env_runner_group.foreach_env_runner(lambda r: (r.worker_index, os.getpid()), local_env_runner=False)
    )


def runner_weights(algo, index):
    def get(runner):
        return {k: np.asarray(v).copy() for k, v in runner.module.get_state().items() if "tp_head" not in k}

    return algo.env_runner_group.foreach_env_runner(get, remote_worker_ids=[index], local_env_runner=False)[0]


def _kill_and_train(algo, rejoined, on_kill=lambda: None):
    """Train once, kill worker 1, then train until `rejoined(results)` or a deadline; return what happened."""
    before = pids(algo)
    initial_weights = runner_weights(algo, 1)
    results = [algo.train()]
    on_kill()
    os.kill(before[1], signal.SIGKILL)

    def restarted_and_rejoined(new_results):
        now = pids(algo) if algo.env_runner_group.num_healthy_remote_env_runners() == 2 else {}
        return now.get(1, before[1]) != before[1] and rejoined(results + new_results)

    results += train_until(algo, restarted_and_rejoined)
    return before, initial_weights, results


def lifetime_steps(result):
    # An iteration in which no rollout arrived reports no count: IMPALA's right after the kill, or
    # A3C's first on a loaded machine (0 at the top level and no `env_runners` section at all).
    return result.get("num_env_steps_sampled_lifetime") or metric(result, "env_runners/num_env_steps_sampled_lifetime")


def check_survived(algo, before, initial_weights, results, in_flight_steps):
    after = pids(algo)
    assert algo.env_runner_group.num_healthy_remote_env_runners() == 2
    assert after[1] != before[1], "worker 1 was not restarted"
    assert after[2] == before[2], "the surviving worker must not be restarted"
    assert algo._counters["total_num_restored_workers"] >= 1
    # The restarted worker holds trained weights, not the seeded initial ones.
    restarted = runner_weights(algo, 1)
    assert any(not np.array_equal(restarted[k], initial_weights[k]) for k in restarted)
    # Training continued: env steps grew every iteration and the TP loss stayed finite.
    steps = [lifetime_steps(r) for r in results if lifetime_steps(r) is not None]
    assert len(steps) >= 2 and steps == sorted(steps) and steps[-1] > steps[0]
    assert np.isfinite(results[-1]["learners"]["default_policy"]["tp_loss"])
    # Episodes: none longer than CartPole allows, and (recorded once each) their steps add up to
    # no more than were sampled, up to the rollouts in flight when the last iteration ended
    # (an episode is recorded when it ends, its steps are counted when its rollout arrives).
    episodes = [e for r in results for e in r[EPISODES_KEY]]
    assert episodes and all(1 <= e.length <= 500 and e.episode_return == e.length for e in episodes)
    assert all(e.outcome == "" for e in episodes), "CartPole reports no winner"
    assert sum(e.length for e in episodes) <= steps[-1] + in_flight_steps


def test_a3c_worker_process_dies_and_rejoins_with_current_weights(ray_session):
    # Workers report their step counts with every update, so the episodes recorded can be held
    # against the steps counted below. (By default a worker reports every 0.25 s: the count then
    # trails the recorded episodes by up to that much sampling, and a killed worker takes its
    # unreported counts with it; docs/a3c.md.)
    config = two_cartpole_workers(A3CConfig().training(metrics_report_interval_s=0))
    algo = config.build_algo()
    try:
        crash = {}

        def rejoined(results):
            # Worker 1's updates computed on weights newer than the crash come from the new process
            # (a fresh process that got no weights would report version 0).
            return any(u[0] == 1 and u[1] > crash["version"] for u in results[-1]["a3c"]["updates"])

        def on_kill():
            crash["version"] = algo._central_learner.weights_version

        before, initial, results = _kill_and_train(algo, rejoined, on_kill)
        assert rejoined(results), "the restarted A3C worker never sent gradients"
        assert any(u[0] == 2 for r in results[1:] for u in r["a3c"]["updates"]), "worker 2 must keep training"
        check_survived(algo, before, initial, results, in_flight_steps=2 * config.t_max)
    finally:
        algo.stop()


def test_impala_worker_process_dies_and_rejoins_with_current_weights(ray_session):
    config = two_cartpole_workers(
        IMPALAConfig()
        .env_runners(rollout_fragment_length=50)
        .learners(num_learners=0)
        .training(train_batch_size_per_learner=100)
    )
    algo = config.build_algo()
    try:
        seq = {"first": None}

        def rejoined(results):
            # IMPALA broadcasts weights only to workers whose samples arrived: a growing
            # weights sequence number on the new process means it samples and learns along.
            current = algo.env_runner_group.foreach_env_runner(
                lambda r: r._weights_seq_no, remote_worker_ids=[1], local_env_runner=False
            )[0]
            if seq["first"] is None:
                seq["first"] = current
                return False
            return current > seq["first"] > 0

        before, initial, results = _kill_and_train(algo, rejoined)
        assert rejoined(results), "the restarted IMPALA worker never got fresh weights"
        check_survived(algo, before, initial, results, in_flight_steps=2 * 2 * 50)
    finally:
        algo.stop()


@pytest.mark.parametrize("config_file", sorted(p.name for p in (REPO / "tune_configs").glob("*.yaml")))
def test_every_shipped_config_restarts_failed_env_runners(config_file):
    study = load_study_file(str(REPO / "tune_configs" / config_file), [])
    assert study.max_failures != 0, "a shipped study must retry failed trials"
    for _, settings in expand_trials(study)[:4]:
        config = build_algorithm_config(settings)
        assert config.restart_failed_env_runners is True
