"""The episode-length tracker under real Ray: window, pooling, isolation, checkpoints, restarts."""

import pytest
import ray
from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.algorithms.ppo import PPOConfig

from rl_tp import with_terminal_prediction
from rl_tp.tp import tracker as tracker_module
from rl_tp.tp.tracker import EpisodeLengthTracker, TrackerClient
from tests.tp.helpers import StepCounterEnv
from tests.waiting import ray_transient, wait_until

pytestmark = pytest.mark.usefixtures("ray_session")


def _eventually(predicate, timeout_s=20.0, what="the tracker's answer"):
    return wait_until(predicate, timeout_s, what, interval_s=0.1, transient=ray_transient())


def _ppo(env_config, num_env_runners=0):
    config = (
        PPOConfig()
        .environment(StepCounterEnv, env_config=env_config)
        .env_runners(num_env_runners=num_env_runners, rollout_fragment_length=25)
        .training(train_batch_size=50 * max(1, num_env_runners), minibatch_size=25, num_epochs=1)
    )
    return with_terminal_prediction(config, tp_coeff=0.5).build_algo()


def test_tracker_actor_window_and_state():
    tracker = EpisodeLengthTracker.remote("mean", 100, 0.99)
    assert ray.get(tracker.mean.remote()) is None
    tracker.report.remote(list(range(1, 151)))
    assert ray.get(tracker.mean.remote()) == pytest.approx(100.5)  # Mean of 51..150.
    state = ray.get(tracker.get_state.remote())
    assert len(state["lengths"]) == 100 and state["total_reported"] == 150
    other = EpisodeLengthTracker.remote("mean", 100, 0.99)
    ray.get(other.set_state.remote(state))
    assert ray.get(other.mean.remote()) == pytest.approx(100.5)


def test_client_never_blocks_and_restarted_tracker_masks_until_new_data():
    tracker = EpisodeLengthTracker.remote("ema", 100, 0.99)
    client = TrackerClient(tracker)
    client.report([10, 20])
    assert client.latest_mean() is None  # First call only sends the request.
    assert _eventually(client.latest_mean) == pytest.approx(0.99 * 10 + 0.01 * 20)

    ray.kill(tracker, no_restart=False)  # The actor restarts with an empty estimator.
    # The restarted tracker answers "unknown": the client masks TP instead of keeping a stale N.
    _eventually(
        lambda: client.latest_mean() is None and client.cached_mean is None and ray.get(tracker.mean.remote()) is None,
        timeout_s=30,
        what="the restarted tracker to answer 'unknown'",
    )
    client.report([30])
    assert _eventually(client.latest_mean, timeout_s=30) == pytest.approx(30.0)


def test_client_asks_at_most_once_per_poll_interval(monkeypatch):
    tracker = EpisodeLengthTracker.remote("mean", 100, 0.99)
    client = TrackerClient(tracker)
    monkeypatch.setattr(tracker_module, "POLL_INTERVAL_S", 3600.0)
    assert client.latest_mean() is None  # Sends the first request (before any length was reported).
    client.report([12])
    _eventually(lambda: ray.get(tracker.mean.remote()) == 12.0, what="the tracker to hold the report")
    # Within the interval the client neither collects the reply nor asks again: it keeps its answer.
    assert all(client.latest_mean() is None for _ in range(100))
    monkeypatch.setattr(tracker_module, "POLL_INTERVAL_S", 0.0)
    assert _eventually(client.latest_mean) == pytest.approx(12.0)


def test_lengths_are_pooled_over_two_env_runners():
    algo = _ppo({"length_by_worker": {1: 5, 2: 9}}, num_env_runners=2)
    try:
        result = {}
        for _ in range(2):
            result = algo.train()
        episodes = result["env_runners"]["num_episodes_lifetime"]
        tracker = algo._rl_tp_tracker
        state = _eventually(lambda: (s := ray.get(tracker.get_state.remote()))["total_reported"] >= episodes and s)
        assert set(state["lengths"]) == {5.0, 9.0}
        assert len(state["lengths"]) == min(100, state["total_reported"])
        # Inference-only EnvRunner copies carry no TP head.
        assert algo.env_runner_group.foreach_env_runner(
            lambda er: hasattr(er.module, "tp_head"), local_env_runner=False
        ) == [False, False]
    finally:
        algo.stop()


def test_concurrent_algorithms_keep_separate_counts_and_checkpoint_restores_window(tmp_path):
    short, long = _ppo({"length": 5}), _ppo({"length": 13})
    try:
        for _ in range(2):
            short.train()
            long.train()
        short_tracker, long_tracker = short._rl_tp_tracker, long._rl_tp_tracker
        assert _eventually(lambda: ray.get(short_tracker.mean.remote())) == 5.0
        assert _eventually(lambda: ray.get(long_tracker.mean.remote())) == 13.0
        tracker_names = [name for name in ray.util.list_named_actors() if name.startswith("tp_tracker_")]
        assert len(set(tracker_names)) == 2

        saved = ray.get(long_tracker.get_state.remote())
        checkpoint = long.save_to_path(str(tmp_path / "ckpt"))
    finally:
        short.stop()
        long.stop()

    restored = Algorithm.from_checkpoint(checkpoint)
    try:
        restored_state = ray.get(restored._rl_tp_tracker.get_state.remote())
        assert restored_state["lengths"] == saved["lengths"]
        assert restored_state["total_reported"] == saved["total_reported"]
        restored.train()  # Training continues from the restored N.
        assert ray.get(restored._rl_tp_tracker.num_reported.remote()) > saved["total_reported"]
    finally:
        restored.stop()
