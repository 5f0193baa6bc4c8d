"""The TP tracker actor's process is killed; and TP on episodes that never end warns once.

Real Ray, real PPO-TP: the tracker's process is found with a remote call
returning `os.getpid()` and killed with SIGKILL.
"""

import logging
import os
import pickle
import signal
from pathlib import Path

import ray
from ray.rllib.algorithms.ppo import PPOConfig

import rl_tp
import rl_tp.tp.tracker
from rl_tp.tp.callbacks import INACTIVE_WARNING
from rl_tp.tp.learner import TRACKER_STATE_KEY
from tests.reliability.envs import NeverEndingEnv
from tests.timescale import scaled
from tests.waiting import ray_transient, train_until, wait_until


def ppo_tp(env="CartPole-v1", tp_coeff=0.5):
    config = (
        PPOConfig()
        .environment(env)
        .env_runners(num_env_runners=0)
        .training(train_batch_size_per_learner=128, minibatch_size=64, num_epochs=1)
        .rl_module(model_config={"fcnet_hiddens": [16]})
        .debugging(seed=0)
    )
    return rl_tp.with_terminal_prediction(config, tp_coeff=tp_coeff)


def pid_of(actor) -> int:
    """The actor's process id; waits (retrying timed-out calls) while Ray restarts it."""
    return wait_until(
        lambda: ray.get(actor.__ray_call__.remote(lambda self: os.getpid()), timeout=scaled(20)),
        120,
        "the actor's pid",
        transient=ray_transient(),
    )


def local_learner(algo):
    return algo.learner_group._learner


def test_killed_tracker_restarts_masks_targets_and_restores_from_checkpoint(ray_session, tmp_path, monkeypatch):
    # Every `latest_mean` call polls (no 0.1 s throttle: tests/tp/test_tracker.py covers it), so the
    # steps below see each request and reply of the Learner's client as they happen.
    monkeypatch.setattr(rl_tp.tp.tracker, "POLL_INTERVAL_S", 0.0)
    algo = ppo_tp().build_algo()
    try:
        tracker = algo._rl_tp_tracker
        train_until(
            algo,
            lambda _: (
                ray.get(tracker.num_reported.remote()) > 0 and local_learner(algo)._tp_client.cached_mean is not None
            ),
        )
        checkpoint = algo.save(str(tmp_path / "ckpt")).checkpoint.path
        with open(Path(checkpoint) / "learner_group" / "learner" / "state.pkl", "rb") as handle:
            saved_window = pickle.load(handle)[TRACKER_STATE_KEY]
        assert saved_window["total_reported"] > 0 and saved_window["lengths"]
        client = local_learner(algo)._tp_client
        assert client.cached_mean is not None

        old_pid = pid_of(tracker)
        os.kill(old_pid, signal.SIGKILL)
        new_pid = pid_of(tracker)  # Blocks until Ray has restarted the actor (max_restarts=-1).
        assert new_pid != old_pid
        assert ray.get(tracker.num_reported.remote()) == 0, "the restarted tracker must start empty"

        # The Learner keeps one request in flight (N lags one update): the reply to the first
        # request sent after the restart comes from the empty tracker, so N is None and every
        # TP mask is zero until new episodes are reported.
        client.latest_mean()
        wait_until(
            lambda: ray.wait([client._pending], timeout=0)[0],
            30,
            "the tracker's reply to the Learner's request",
            interval_s=0.05,
        )
        assert client.latest_mean() is None
        assert rl_tp.tp.targets.tp_targets([0, 5, 9], client.cached_mean)[1].sum() == 0

        # Training goes on; N is rebuilt from episodes reported after the restart only.
        result = train_until(algo, lambda _: ray.get(tracker.num_reported.remote()) > 0)[-1]
        assert "learners" in result and result["training_iteration"] >= 2
        after = ray.get(tracker.get_state.remote())
        assert 0 < after["total_reported"] <= result["env_runners"]["num_episodes_lifetime"]

        # Restoring the checkpoint puts the checkpointed window back into the (restarted) tracker.
        algo.restore(checkpoint)
        assert ray.get(tracker.get_state.remote()) == saved_window
        mean = sum(saved_window["lengths"]) / len(saved_window["lengths"])
        assert abs(local_learner(algo)._tp_client.cached_mean - mean) < 1e-6
    finally:
        algo.stop()


def _inactive_warnings(caplog):
    return [r for r in caplog.records if r.levelno == logging.WARNING and r.getMessage() == INACTIVE_WARNING]


def test_episodes_that_never_end_log_one_inactive_warning(ray_session, caplog):
    caplog.set_level(logging.WARNING, logger="rl_tp.tp.callbacks")
    algo = ppo_tp(env=NeverEndingEnv).build_algo()
    try:
        results = [algo.train() for _ in range(3)]
        assert ray.get(algo._rl_tp_tracker.num_reported.remote()) == 0
        assert results[-1]["env_runners"].get("num_episodes_lifetime", 0) == 0
    finally:
        algo.stop()
    warnings = _inactive_warnings(caplog)
    assert len(warnings) == 1, [r.getMessage() for r in caplog.records]
    assert (
        "Terminal Prediction is inactive: no episode has finished yet, so N is unknown and TP targets are masked"
        in INACTIVE_WARNING
    )


def test_no_inactive_warning_when_episodes_end_or_tp_is_off(ray_session, caplog):
    caplog.set_level(logging.WARNING, logger="rl_tp.tp.callbacks")
    for config in (ppo_tp(), ppo_tp(env=NeverEndingEnv, tp_coeff=0.0)):
        algo = config.build_algo()
        try:
            algo.train()
            algo.train()
        finally:
            algo.stop()
    assert _inactive_warnings(caplog) == []
