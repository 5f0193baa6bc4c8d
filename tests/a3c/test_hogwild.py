"""A3C's hogwild path (`update_path="hogwild"`): shared parameters and optimizer state, stepped by the workers.

In process: a worker's step of the shared parameters is the central learner's step bit for bit
(Adam, AMSGrad, RMSProp), on random gradients and on a real rollout's A3C-TP loss (whose gradient
`test_vectorised.py` holds to the authors' formula by hand), and `tp_coeff` 0 is the baseline bit
for bit. On Ray: training, the weights version, checkpoints and restore, a worker killed mid-run.
"""

import copy
import os
import pickle

import numpy as np
import pytest
import ray
import torch
from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.core import COMPONENT_RL_MODULE
from ray.rllib.utils.metrics import WEIGHTS_SEQ_NO

import rl_tp
from rl_tp._seams.rllib import env_runner_actor
from rl_tp.algorithms import A3CConfig
from rl_tp.algorithms.a3c.env_runner import A3CEnvRunner
from rl_tp.algorithms.a3c.hogwild import SharedTraining, WorkerOptimizers, optimizer_params
from rl_tp.algorithms.a3c.learner import A3CTorchLearner
from tests.a3c.test_checkpoint_and_faults import _central, _weights
from tests.a3c.test_loss import _learner
from tests.tp.helpers import StepCounterEnv
from tests.waiting import metric, train_until


def _same_weights(source: A3CTorchLearner, *targets: A3CTorchLearner) -> None:
    for target in targets:
        target.module.set_state(source.module.get_state())


def _shared(central: A3CTorchLearner, worker_learner: A3CTorchLearner) -> tuple[SharedTraining, WorkerOptimizers]:
    shared = SharedTraining.create(central, num_slots=2, version=0, env_steps=0)
    return shared, WorkerOptimizers(shared, worker_learner)


@pytest.mark.parametrize("optimizer", ["adam", "adam_amsgrad", "rmsprop_shared"])
def test_a_workers_step_of_the_shared_parameters_is_the_central_learners_bit_for_bit(optimizer):
    reference, central, local = (_learner(optimizer=optimizer) for _ in range(3))
    _same_weights(reference, central, local)
    shared, optimizers = _shared(central, local)
    try:
        rng = np.random.default_rng(0)
        for update in range(5):
            gradients = {name: rng.normal(size=p.shape).astype(np.float32) for name, p in reference.named_parameters()}
            reference.apply_named_gradients(gradients, env_steps_sampled_lifetime=20 * (update + 1))
            assert optimizers.pull() == update
            by_param = {param: torch.from_numpy(gradients[name]) for name, param in local.named_parameters()}
            assert optimizers.step(by_param, skip_non_finite=False)
            assert shared.count(1, 20) == (update + 1, 20 * (update + 1))
        # The driver's learner reads the shared values: its parameters and optimizer state are views of them.
        for (name, expected), (_, param) in zip(reference.named_parameters(), central.named_parameters(), strict=True):
            assert torch.equal(param.detach(), expected.detach()), name
        for expected_param, param in zip(optimizer_params(reference), optimizer_params(central), strict=True):
            expected_state = reference.get_optimizers_for_module("default_policy")[0][1].state[expected_param]
            state = central.get_optimizers_for_module("default_policy")[0][1].state[param]
            assert expected_state.keys() == state.keys()
            for key in state:
                assert torch.equal(state[key], expected_state[key]), key
        optimizers.pull()
        for (name, expected), (_, param) in zip(reference.named_parameters(), local.named_parameters(), strict=True):
            assert torch.equal(param.detach(), expected.detach()), name
    finally:
        shared.close()
    assert not os.path.exists(shared.spec.floats_path)


def test_non_finite_gradients_are_made_finite_or_the_step_skipped():
    central, local = _learner(), _learner()
    _same_weights(central, local)
    shared, optimizers = _shared(central, local)
    try:
        before = [p.detach().clone() for p in optimizer_params(central)]
        bad = {param: torch.full_like(param, float("nan")) for param in optimizer_params(local)}
        assert not optimizers.step(bad, skip_non_finite=True)
        assert all(torch.equal(p, b) for p, b in zip(optimizer_params(central), before, strict=True))
        assert optimizers.step(bad, skip_non_finite=False)  # nan -> 0: Adam's first step on a zero gradient.
        assert all(torch.isfinite(p).all() for p in optimizer_params(central))
    finally:
        shared.close()


def _worker(tp_coeff: float | None, num_envs: int) -> A3CEnvRunner:
    config = (
        A3CConfig()
        .environment(StepCounterEnv, env_config={"length": 5})
        .env_runners(num_envs_per_env_runner=num_envs)
        .rl_module(model_config={"fcnet_hiddens": [8]})
        .training(t_max=4, gamma=0.9)
        .debugging(seed=0)
    )
    if tp_coeff is not None:
        config = rl_tp.with_terminal_prediction(config, tp_coeff=tp_coeff)
    worker = A3CEnvRunner(config=config, worker_index=1, num_workers=1)
    if tp_coeff is not None:
        worker.gradient_learner.fix_mean_episode_length(4.0)
    return worker


def _central_learner_of(worker: A3CEnvRunner) -> A3CTorchLearner:
    spec = worker.config.get_multi_rl_module_spec(
        env=worker.env.unwrapped, spaces=worker.get_spaces(), inference_only=False
    )
    learner = worker.config.learner_class(config=worker.config, module_spec=spec)
    learner.build()
    _same_weights(worker.gradient_learner, learner)
    return learner


def _hogwild_update(worker: A3CEnvRunner, episodes) -> list[torch.Tensor]:
    central = _central_learner_of(worker)
    shared, optimizers = _shared(central, worker.gradient_learner)
    try:
        assert optimizers.pull() == 0
        assert worker.gradient_learner.update_shared_from_episodes(episodes, optimizers, 1, 4) == 1
        return [p.detach().clone() for p in optimizer_params(central)]
    finally:
        shared.close()


@pytest.mark.parametrize("num_envs", [1, 3])
def test_a_hogwild_update_on_a_rollout_is_the_central_update_of_its_gradients(num_envs):
    worker = _worker(tp_coeff=0.5, num_envs=num_envs)
    worker.sample_rollout()  # Chunks that continue an episode, and end one, mid-rollout.
    episodes, _ = worker.sample_rollout()
    central = _central_learner_of(worker)
    central.apply_named_gradients(
        worker.gradient_learner.compute_gradients_from_episodes(copy.deepcopy(episodes)), env_steps_sampled_lifetime=4
    )
    after = _hogwild_update(worker, episodes)
    for expected, param in zip(optimizer_params(central), after, strict=True):
        assert torch.equal(param, expected.detach())


def test_tp_coeff_zero_is_the_baseline_on_the_hogwild_path_bit_for_bit():
    updates = []
    for tp_coeff in (None, 0.0):
        worker = _worker(tp_coeff=tp_coeff, num_envs=3)
        episodes, _ = worker.sample_rollout()
        updates.append(_hogwild_update(worker, episodes))
    baseline, tp_zero = updates
    assert len(tp_zero) == len(baseline) + 2  # TP's head: its weight and bias, untouched by a zero loss...
    for expected, param in zip(baseline, tp_zero, strict=False):  # ...and the network's own parameters first.
        assert torch.equal(param, expected)


def test_a_worker_on_another_machine_is_told_what_the_hogwild_path_needs(tmp_path):
    central, local = _learner(), _learner()
    shared, _ = _shared(central, local)
    shared.close()
    with pytest.raises(RuntimeError, match="is not on this node; update_path='hogwild' needs every EnvRunner"):
        SharedTraining(shared.spec)


def test_an_unknown_update_path_is_refused():
    with pytest.raises(ValueError, match=r"update_path must be one of \('central', 'hogwild'\), got 'shared'"):
        A3CConfig().environment("CartPole-v1").training(update_path="shared").validate()


def test_hogwild_a3c_tp_trains_checkpoints_and_restores(ray_session, cartpole_config, tmp_path):
    config = cartpole_config(seconds_per_iteration=1.0).training(update_path="hogwild")
    algo = rl_tp.with_terminal_prediction(config, tp_coeff=0.5).build_algo()
    try:
        results = train_until(
            algo,
            lambda rs: (
                {u[0] for r in rs for u in r["a3c"]["updates"]} == {1, 2}
                and ray.get(algo._rl_tp_tracker.num_reported.remote()) > 0
            ),
        )
        updates = [u for r in results for u in r["a3c"]["updates"]]
        # Each worker's updates count on (the counts add up without a lock; two updates landing at
        # once may read the same total as their version), and none is lost from the total.
        for worker_index in (1, 2):
            afters = [u[2] for u in updates if u[0] == worker_index]
            assert afters == sorted(set(afters))
        assert all(u[1] < u[2] for u in updates) and len(updates) <= algo._shared.version()
        # A request returns its update records with the metrics of the same rollouts: the env steps
        # sampled and those applied are one count.
        assert results[-1]["env_runners"]["num_env_steps_sampled_lifetime"] == metric(
            results[-1], "learners/__all_modules__/num_env_steps_trained_lifetime"
        )
        learner_results = results[-1]["learners"]["default_policy"]
        assert np.isfinite(learner_results["tp_loss"])
        assert learner_results["default_optimizer_learning_rate"] == pytest.approx(1e-4)
        path = algo.save(str(tmp_path / "ckpt")).checkpoint.path
    finally:
        algo.stop()
    # Workers step on while `save()` runs: the checkpoint's own weights are what must come back.
    learner_folder = os.path.join(path, "learner_group", "learner")
    with open(os.path.join(learner_folder, "state.pkl"), "rb") as file:
        saved_version = pickle.load(file)[WEIGHTS_SEQ_NO]
    with open(os.path.join(learner_folder, COMPONENT_RL_MODULE, "default_policy", "module_state.pkl"), "rb") as file:
        saved_weights = pickle.load(file)
    restored = Algorithm.from_checkpoint(path)
    try:
        assert restored._shared is not None and restored._shared.version() == _central(restored).weights_version
        assert _central(restored).weights_version == saved_version
        for name, value in _weights(restored).items():
            np.testing.assert_array_equal(value, saved_weights[name.split("/", 1)[1]])
        train_until(restored, lambda _: _central(restored).weights_version > saved_version)
        restored.restore(path)  # Rolls the shared parameters back; training goes on from there.
        for name, value in _weights(restored).items():
            np.testing.assert_array_equal(value, saved_weights[name.split("/", 1)[1]])
        train_until(restored, lambda _: _central(restored).weights_version > saved_version)
    finally:
        restored.stop()


def test_a_hogwild_worker_killed_mid_run_leaves_training_going_and_the_parameters_finite(ray_session, cartpole_config):
    config = cartpole_config(seconds_per_iteration=1.0).training(update_path="hogwild", metrics_report_interval_s=1.0)
    algo = config.build_algo()
    try:
        algo.train()
        # Killed inside a request: the worker is in the middle of its rollouts and steps.
        ray.kill(env_runner_actor(algo.env_runner_group, 1), no_restart=False)
        crash_version = algo._shared.version()

        def restarted_updates(result):
            return [u for u in result["a3c"]["updates"] if u[0] == 1 and u[1] > crash_version]

        results = train_until(algo, lambda results: restarted_updates(results[-1]))
        assert any(u[0] == 2 and u[1] >= crash_version for r in results for u in r["a3c"]["updates"])
        assert algo.env_runner_group.num_healthy_remote_env_runners() == 2
        assert all(np.isfinite(value).all() for value in _weights(algo).values())
    finally:
        algo.stop()
