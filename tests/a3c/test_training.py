"""A3C and A3C-TP train on CartPole; updates are asynchronous, one worker's rollout at a time."""

import numpy as np
import pytest
from ray.rllib.core import DEFAULT_MODULE_ID

import rl_tp
from rl_tp.algorithms import A3C
from rl_tp.algorithms.a3c.algorithm import ENV_STEPS_APPLIED_LIFETIME
from rl_tp.algorithms.a3c.learner import TPA3CTorchLearner
from tests.waiting import ACTOR_START_S, Deadline, metric, train_until

T_MAX = 20


@pytest.fixture(scope="module")
def a3c_results(ray_session, cartpole_config):
    """Two iterations of plain A3C (the algorithm is stopped so later tests get the CPUs)."""
    algo = cartpole_config().build_algo()
    try:
        return type(algo), [algo.train() for _ in range(2)]
    finally:
        algo.stop()


def test_a3c_reports_rllibs_standard_keys_and_throughput(a3c_results):
    algo_class, results = a3c_results
    assert algo_class is A3C
    last = results[-1]
    assert last["num_env_steps_sampled_lifetime"] > results[0]["num_env_steps_sampled_lifetime"] > 0
    assert np.isfinite(last["env_runners"]["episode_return_mean"])
    assert last["a3c"]["env_steps_per_s"] > 0 and last["a3c"]["updates_per_s"] > 0
    module_stats = last["learners"]["default_policy"]
    for key in ("policy_loss", "vf_loss", "entropy", "total_loss"):
        assert np.isfinite(module_stats[key]), key
    assert not [key for key in module_stats if key.startswith("tp_")]


def test_updates_are_asynchronous_and_per_worker(a3c_results):
    _, results = a3c_results
    updates = results[0]["a3c"]["updates"]
    workers = [worker for worker, _, _, _, _ in updates]
    assert set(workers) == {1, 2}
    # Interleaved: the stream switches between workers many times, not one block each.
    switches = sum(a != b for a, b in zip(workers, workers[1:], strict=False))
    assert switches >= len(updates) // 4
    # One update per rollout: each applies exactly one worker's t_max steps and
    # advances the weights by one version.
    versions_after = [after for _, _, after, _, _ in updates]
    assert versions_after == list(range(versions_after[0], versions_after[0] + len(updates)))
    assert all(steps == T_MAX for _, _, _, steps, _ in updates)
    episodes_of = {w: {e for worker, _, _, _, ids in updates if worker == w for e in ids} for w in (1, 2)}
    assert not episodes_of[1] & episodes_of[2]
    # Workers act on slightly stale weights: another worker's update often lands in between.
    lags = [after - 1 - used for _, used, after, _, _ in updates]
    assert min(lags) >= 0 and max(lags) >= 1


def test_an_iteration_with_one_update_reports_a_list_of_one_record(ray_session, cartpole_config):
    # One worker, one request in flight and no minimum time: each train() applies at most one update,
    # which RLlib's results compilation would unwrap from its list.
    config = cartpole_config(seconds_per_iteration=0).env_runners(num_env_runners=1)
    algo = config.reporting(min_sample_timesteps_per_iteration=0).build_algo()
    try:
        results = train_until(algo, lambda results: sum(len(r["a3c"]["updates"]) == 1 for r in results) >= 2)
    finally:
        algo.stop()
    assert sum(len(r["a3c"]["updates"]) == 1 for r in results) >= 2, [r["a3c"]["updates"] for r in results]
    for result in results:
        updates = result["a3c"]["updates"]
        assert isinstance(updates, list) and all(isinstance(u, tuple) and len(u) == 5 for u in updates), updates
        assert all(worker == 1 and steps == T_MAX for worker, _, _, steps, _ in updates)


def test_tp_metrics_appear_only_with_tp_on(ray_session, cartpole_config):
    # One worker: TP's metrics are the central learner's (the asynchronous updates of two: the module fixture).
    config = cartpole_config(seconds_per_iteration=1.0).env_runners(num_env_runners=1)
    config = rl_tp.with_terminal_prediction(config, tp_coeff=0.5)
    assert config.learner_class is TPA3CTorchLearner
    algo = config.build_algo()
    try:
        # N becomes known once the tracker actor is up and episodes have finished.
        results = train_until(
            algo, lambda results: metric(results[-1], "learners/default_policy/tp_valid_fraction", 0) > 0
        )
        central = algo.learner_group.foreach_learner(lambda learner: learner).result_or_errors[0].get()
        assert hasattr(central.module["default_policy"], "tp_head")
    finally:
        algo.stop()
    stats = results[-1]["learners"]["default_policy"]
    assert np.isfinite(stats["tp_loss"])
    assert stats["tp_valid_fraction"] > 0
    assert stats["tp_episode_len_mean"] > 0
    assert 0 < stats["tp_target_mean"] <= 1
    assert results[-1]["a3c"]["updates_per_s"] > 0


LR_SCHEDULE = [[0, 1e-3], [4000, 1e-4]]
STEPS_APPLIED = "learners/__all_modules__/num_env_steps_trained_lifetime"
LR_REPORTED = "learners/default_policy/default_optimizer_learning_rate"


def _scheduled_lr(env_steps: float) -> float:
    return float(np.interp(env_steps, *zip(*LR_SCHEDULE, strict=True)))


def test_lr_schedule_follows_the_env_steps_applied_and_is_checkpointed(ray_session, cartpole_config, tmp_path):
    # Every update reports, so an iteration's reported lr holds that iteration's updates only.
    config = cartpole_config(seconds_per_iteration=0.5).training(lr=LR_SCHEDULE, metrics_report_interval_s=0)
    algo = config.build_algo()

    def central_lr() -> float:
        return algo._central_learner.get_optimizer(DEFAULT_MODULE_ID).param_groups[0]["lr"]

    try:
        results, observed = [], []  # observed: (env steps applied, central lr) after each iteration
        checkpoint = None  # Saved after the first iteration with an update.
        deadline = Deadline(ACTOR_START_S)
        while deadline.remaining() > 0 and not (len(observed) >= 2 and observed[-1][0] > observed[-2][0] >= 4000):
            results.append(algo.train())
            observed.append((metric(results[-1], STEPS_APPLIED, 0), central_lr()))
            if checkpoint is None and observed[-1][0] > 0:
                checkpoint = algo.save(str(tmp_path / "ckpt")).checkpoint.path
                saved_steps, saved_lr = observed[-1]
        # Past the schedule's end, with an iteration of updates all beyond it.
        assert len(observed) >= 2 and observed[-1][0] > observed[-2][0] >= 4000, observed
        # The clock is the env steps of the rollouts applied: every update's, as its record says.
        assert observed[-1][0] == sum(steps for r in results for _, _, _, steps, _ in r["a3c"]["updates"])
        for steps, lr in observed:
            assert lr == pytest.approx(_scheduled_lr(steps), rel=1e-6), (steps, lr)
        assert any(1e-4 * 1.01 < lr < 1e-3 * 0.99 for _, lr in observed), observed  # Not only its two ends.
        # The lr reported is the central learner's, of the iteration's own updates.
        for previous, result in zip([(0, 1e-3), *observed], results, strict=False):
            reported = metric(result, LR_REPORTED)
            if result["a3c"]["updates"]:
                end = metric(result, STEPS_APPLIED)
                assert _scheduled_lr(end) * (1 - 1e-6) <= reported <= _scheduled_lr(previous[0]) * (1 + 1e-6)
        assert metric(results[-1], LR_REPORTED) == pytest.approx(1e-4, rel=1e-6)

        # Restored, the clock and the lr go back to the checkpoint's and go on from there.
        algo.restore(checkpoint)
        assert algo.metrics.peek(ENV_STEPS_APPLIED_LIFETIME) == saved_steps > 0
        assert saved_lr == pytest.approx(_scheduled_lr(saved_steps), rel=1e-6)
        assert central_lr() == saved_lr
        result = train_until(algo, lambda results: metric(results[-1], STEPS_APPLIED, 0) > saved_steps)[-1]
        assert metric(result, STEPS_APPLIED) > saved_steps
        assert central_lr() == pytest.approx(_scheduled_lr(metric(result, STEPS_APPLIED)), rel=1e-6)
    finally:
        algo.stop()


def test_two_requests_in_flight_keep_each_worker_queued_and_send_weights_only_when_new(ray_session, cartpole_config):
    config = cartpole_config(seconds_per_iteration=1.0).env_runners(max_requests_in_flight_per_env_runner=2)
    algo = config.build_algo()
    try:
        results = [algo.train() for _ in range(2)]
        # Every worker holds its current and its next request.
        assert sorted(algo._requests.values()) == [1, 1, 2, 2]
    finally:
        algo.stop()
    updates = [u for r in results for u in r["a3c"]["updates"]]
    assert {worker for worker, _, _, _, _ in updates} == {1, 2}
    versions_after = [after for _, _, after, _, _ in updates]
    assert versions_after == list(range(versions_after[0], versions_after[0] + len(updates)))
    # Each worker's two first requests were sent with the initial weights: the queued one ran on
    # the weights the worker already held (it was sent none), so both report version 0.
    for worker in (1, 2):
        used = [used for w, used, _, _, _ in updates if w == worker]
        assert used[:2] == [0, 0]
        assert used == sorted(used) and used[-1] > 0  # later requests bring newer weights
    # The price: a queued request's weights miss at least the worker's own last update.
    lags = [after - 1 - used for _, used, after, _, _ in updates]
    assert min(lags) >= 0 and np.mean(lags) >= 1


@pytest.mark.parametrize("bad", [0, 1.5, True])
def test_requests_in_flight_must_be_a_positive_integer(cartpole_config, bad):
    config = cartpole_config().env_runners(max_requests_in_flight_per_env_runner=bad)
    with pytest.raises(ValueError, match="max_requests_in_flight_per_env_runner must be an integer >= 1"):
        config.validate()


@pytest.mark.parametrize("bad", [-0.1, "0.25", True, float("nan")])
def test_metrics_report_interval_must_be_seconds_at_least_zero(cartpole_config, bad):
    config = cartpole_config().training(metrics_report_interval_s=bad)
    with pytest.raises(ValueError, match="metrics_report_interval_s must be a number of seconds >= 0"):
        config.validate()
