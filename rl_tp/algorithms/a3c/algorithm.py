"""`A3C`: asynchronous advantage actor-critic (Mnih et al. 2016) on RLlib's new API stack.

Data flow: every EnvRunner (worker) holds its own copy of the network, samples
`t_max` steps, computes the A3C loss and its gradients locally and sends the
gradients, keyed by parameter name, to the central learner on the driver. The
driver keeps one request in flight per healthy worker (the paper's A3C; see
below for more). Whenever any worker's gradients arrive, the central learner
applies them alone (one optimizer step, no batching across workers, no waiting
for the others) and sends the new weights to that worker only, together with
its next request. Workers therefore act on slightly stale weights, as in the
paper.

With `env_runners(max_requests_in_flight_per_env_runner=2)` a worker also holds
its next request while it works on the current one, so it never waits for the
round trip to the driver (gradients out, the update, new weights back); the
price is one more update of policy lag per worker. A queued request whose
weights the worker already holds carries none.

With `training(update_path="hogwild")` (one machine) there is no central step: parameters and
optimizer state live in shared memory and every worker steps them itself after each rollout,
lock-free, as the paper's A3C (`hogwild.py`). The driver then only keeps one long request in
flight per worker (rollouts for `metrics_report_interval_s`, then their update records and
metrics), records what the workers did, and holds the shared parameters for checkpoints and
evaluation.

This differs from IMPALA, which ships trajectories (not gradients) to the
learner, batches several workers' rollouts into one update and corrects the
off-policy lag with V-trace.
"""

from __future__ import annotations

import time
from collections import Counter
from typing import Any

import ray
import torch
from ray.exceptions import RayError
from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.core.learner.learner import Learner
from ray.rllib.env.env_runner_group import EnvRunnerGroup
from ray.rllib.utils.metrics import (
    ALL_MODULES,
    ENV_RUNNER_RESULTS,
    LEARNER_RESULTS,
    NUM_ENV_STEPS_TRAINED,
    NUM_ENV_STEPS_TRAINED_LIFETIME,
)
from ray.rllib.utils.numpy import convert_to_numpy

from rl_tp._seams.rllib import (
    count_restored_env_runners,
    env_runner_actor,
    mark_env_runner_unhealthy,
    set_weights_seq_no,
)
from rl_tp.algorithms.a3c.config import A3CConfig
from rl_tp.algorithms.a3c.hogwild import SharedTraining

SET_STATE_WAIT_S = 60.0
"""Longest a restore waits for hogwild requests in flight (each lasts about `metrics_report_interval_s`)."""

UPDATES_KEY = "a3c"
"""Results key of A3C's own metrics (`a3c/updates`, `a3c/env_steps_per_s`, ...)."""

ENV_STEPS_APPLIED_LIFETIME = (LEARNER_RESULTS, ALL_MODULES, NUM_ENV_STEPS_TRAINED_LIFETIME)
"""Env steps of every rollout whose gradients the central learner applied: the lr schedule's clock."""


class A3C(Algorithm):
    """A3C and, with `rl_tp.with_terminal_prediction(A3CConfig(), ...)`, A3C-TP."""

    @classmethod
    def get_default_config(cls) -> A3CConfig:
        return A3CConfig()

    def setup(self, config) -> None:
        if config.num_torch_threads:
            # One small optimizer step per rollout: extra intra-op threads only add overhead.
            torch.set_num_threads(config.num_torch_threads)
        super().setup(config)
        # The central learner is the LearnerGroup's local Learner (num_learners=0).
        self._central_learner: Learner = (
            self.learner_group.foreach_learner(lambda learner: learner).result_or_errors[0].get()
        )
        self._requests: dict[ray.ObjectRef, int] = {}  # in-flight request -> worker index
        self._sent_version: dict[int, int] = {}  # worker index -> weights version last sent to it
        self._weights_ref: ray.ObjectRef | None = None
        self._weights_ref_version = -1
        self._rate_iteration = -1
        self._rate_start = 0.0
        self._rate_updates = 0
        self._rate_env_steps = 0
        self._shared: SharedTraining | None = None
        if config.update_path == "hogwild":
            self._check_env_runners_on_this_node()
            self._shared = SharedTraining.create(
                self._central_learner,
                num_slots=config.num_env_runners + 1,
                version=self._central_learner.weights_version,
                env_steps=self.metrics.peek(ENV_STEPS_APPLIED_LIFETIME, default=0),
            )

    def _check_env_runners_on_this_node(self) -> None:
        here = ray.get_runtime_context().get_node_id()
        nodes = self.env_runner_group.foreach_env_runner(
            lambda env_runner: ray.get_runtime_context().get_node_id(), local_env_runner=False
        )
        elsewhere = sum(node != here for node in nodes)
        if elsewhere:
            raise ValueError(
                "A3C update_path='hogwild' shares memory between the driver and its workers: every EnvRunner must "
                f"run on the driver's node, but {elsewhere} of {len(nodes)} do not "
                "(update_path='central' runs on a cluster)"
            )

    def step(self) -> dict[str, Any]:
        """RLlib's iteration, with `a3c/updates` always a list of update records (empty if none).

        RLlib's results compilation unwraps every one-item list to its item, so an
        iteration with exactly one update (a loaded machine, one worker) would report
        that record itself, a tuple, where every other iteration reports a list; one
        with no update at all would have no such key.
        """
        result = super().step()
        updates = result.setdefault(UPDATES_KEY, {}).get("updates")
        if isinstance(updates, tuple):
            updates = [updates]
        result[UPDATES_KEY]["updates"] = updates if isinstance(updates, list) else []  # None, or NaN
        return result

    def training_step(self) -> None:
        """Apply every gradient that is ready, one worker at a time, then return to RLlib's loop.

        Blocks (without spinning) for at most `wait_timeout_s` until some
        worker's gradients are ready; RLlib calls this repeatedly until
        `min_time_s_per_iteration` / `min_sample_timesteps_per_iteration` is met.
        """
        self._start_rate_window_if_new_iteration()
        self._dispatch_to_idle_workers()
        if not self._requests:
            time.sleep(self.config.wait_timeout_s)  # All workers are down; RLlib restores them between steps.
            return
        ready, _ = ray.wait(list(self._requests), num_returns=1, timeout=self.config.wait_timeout_s)
        if ready:
            # Also take whatever else is ready now, so no gradient waits for the next call.
            ready, _ = ray.wait(list(self._requests), num_returns=len(self._requests), timeout=0)
        env_runner_metrics: list[dict[str, Any]] = []
        learner_metrics: list[dict[str, Any]] = []
        for ref in ready:
            result = self._collect(ref)
            if result is not None:
                self._apply(result)
                if result["env_runner_metrics"] is not None:  # Reported every `metrics_report_interval_s`.
                    env_runner_metrics.append(result["env_runner_metrics"])
                    learner_metrics.append(result["learner_metrics"])
        if env_runner_metrics:
            self.metrics.aggregate(env_runner_metrics, key=ENV_RUNNER_RESULTS)
            # The central learner's own metrics (the lr it applied, `<optimizer>_learning_rate`) join the
            # workers' reports, which also drains them: nothing else ever reduces them.
            self.metrics.aggregate([self._central_learner.metrics.reduce(), *learner_metrics], key=LEARNER_RESULTS)
        self._log_rates()

    def _collect(self, ref: ray.ObjectRef) -> dict[str, Any] | None:
        """The worker's result, or None (worker marked unhealthy) if it failed and failures are tolerated."""
        worker_index = self._requests.pop(ref)
        try:
            return ray.get(ref)
        except RayError:
            if not (self.config.restart_failed_env_runners or self.config.ignore_env_runner_failures):
                raise
            mark_env_runner_unhealthy(self.env_runner_group, worker_index)
            return None

    def _apply(self, result: dict[str, Any]) -> None:
        """Central path: one optimizer step with the result's gradients; hogwild: record the worker's own steps."""
        if self._shared is not None:
            self._dispatch(result["worker_index"])
            for record in result["updates"]:
                self._record_update(*record)
            set_weights_seq_no(self._central_learner, self._shared.version())  # Checkpointed with the learner.
            return
        self._apply_central(result)

    def _apply_central(self, result: dict[str, Any]) -> None:
        """One optimizer step with one worker's gradients; that worker gets the new weights and its next request.

        The lr schedule's clock is the env steps of every rollout applied so far, this one
        included (`learners/__all_modules__/num_env_steps_trained_lifetime`, checkpointed with
        the metrics): RLlib's `num_env_steps_sampled_lifetime` as the driver knows it exactly,
        where the EnvRunners' own count trails by up to `metrics_report_interval_s`.
        """
        env_steps = result["env_steps"]
        env_steps_lifetime = self.metrics.peek(ENV_STEPS_APPLIED_LIFETIME, default=0) + env_steps
        version_after = self._central_learner.apply_named_gradients(
            result["gradients"], env_steps_sampled_lifetime=env_steps_lifetime
        )
        self._dispatch(result["worker_index"])
        self._record_update(
            result["worker_index"],
            result["weights_version"],
            version_after,
            env_steps,
            tuple(episode_id for episode_id, _, _, _ in result["episode_chunks"]),
            result["sample_s"],
            result["gradient_s"],
        )

    def _record_update(
        self,
        worker_index: int,
        weights_version: int,
        version_after: int,
        env_steps: int,
        episode_ids: tuple[str, ...],
        sample_s: float,
        gradient_s: float,
    ) -> None:
        """One update's record (`a3c/updates`), its lag and timings, and its env steps on the lr schedule's clock."""
        self.metrics.log_value(
            (UPDATES_KEY, "updates"),
            (worker_index, weights_version, version_after, env_steps, episode_ids),
            reduce="item_series",
            window=self.config.update_log_window,
        )
        lag = version_after - 1 - weights_version
        self.metrics.log_value((UPDATES_KEY, "policy_lag"), lag, reduce="mean", window=100)
        self.metrics.log_value((UPDATES_KEY, "worker_sample_s"), sample_s, reduce="mean", window=100)
        self.metrics.log_value((UPDATES_KEY, "worker_gradient_s"), gradient_s, reduce="mean", window=100)
        self.metrics.log_value((UPDATES_KEY, "num_updates_lifetime"), 1, reduce="lifetime_sum")
        self.metrics.log_value((LEARNER_RESULTS, ALL_MODULES, NUM_ENV_STEPS_TRAINED), env_steps, reduce="sum")
        self.metrics.log_value(ENV_STEPS_APPLIED_LIFETIME, env_steps, reduce="lifetime_sum")
        self._rate_updates += 1
        self._rate_env_steps += env_steps

    def _dispatch_to_idle_workers(self) -> None:
        """Top up every healthy worker (new, restarted, restored) to its requests in flight, with current weights."""
        in_flight = Counter(self._requests.values())
        for worker_index in self.env_runner_group.healthy_env_runner_ids():
            for _ in range(self.config.max_requests_in_flight_per_env_runner - in_flight[worker_index]):
                self._dispatch(worker_index)

    def _dispatch(self, worker_index: int) -> None:
        # The worker's own actor handle, so the driver can wait on whichever worker finishes
        # first (`rl_tp._seams.rllib.env_runner_actor` says why not the group's async requests).
        actor = env_runner_actor(self.env_runner_group, worker_index)
        if self._shared is not None:
            ref = actor.train_on_shared_weights.remote(
                shared=self._shared.spec, seconds=self.config.metrics_report_interval_s
            )
            self._requests[ref] = worker_index
            return
        version = self._central_learner.weights_version
        weights = None  # The worker already holds (or is sent, with an earlier request) this version.
        if self._sent_version.get(worker_index) != version:
            if self._weights_ref_version != version:
                self._weights_ref = ray.put(convert_to_numpy(self._central_learner.module.get_state()))
                self._weights_ref_version = version
            weights = self._weights_ref
            self._sent_version[worker_index] = version
        ref = actor.sample_and_compute_gradients.remote(weights=weights, weights_version=version)
        self._requests[ref] = worker_index

    def restore_env_runners(self, env_runner_group: EnvRunnerGroup) -> list[int]:
        """Bring back crashed workers; they get the current weights with their next request."""
        if env_runner_group is not self.env_runner_group:
            return super().restore_env_runners(env_runner_group)
        restored = env_runner_group.probe_unhealthy_env_runners()
        if restored:
            count_restored_env_runners(self, len(restored))
            # Results still pending from the crashed actors can never arrive; the new processes hold no weights.
            self._requests = {ref: w for ref, w in self._requests.items() if w not in restored}
            for worker_index in restored:
                self._sent_version.pop(worker_index, None)
        return restored

    def set_state(self, state) -> None:
        if self._shared is not None and self._requests:
            # Hogwild workers step the shared parameters until their requests end: let them, then overwrite.
            ray.wait(list(self._requests), num_returns=len(self._requests), timeout=SET_STATE_WAIT_S)
        super().set_state(state)
        # Gradients in flight were computed from the pre-restore weights: drop them.
        self._requests = {}
        self._sent_version = {}
        self._weights_ref_version = -1
        if self._shared is not None:  # The restored values (now the learner's own tensors) become the shared ones.
            self._shared.load_from(
                self._central_learner,
                version=self._central_learner.weights_version,
                env_steps=self.metrics.peek(ENV_STEPS_APPLIED_LIFETIME, default=0),
            )

    def cleanup(self) -> None:
        super().cleanup()
        if self._shared is not None:
            self._shared.close()

    def _start_rate_window_if_new_iteration(self) -> None:
        if self._rate_iteration != self.iteration:
            self._rate_iteration = self.iteration
            self._rate_start = time.perf_counter()
            self._rate_updates = 0
            self._rate_env_steps = 0

    def _log_rates(self) -> None:
        elapsed = max(time.perf_counter() - self._rate_start, 1e-9)
        self.metrics.log_value((UPDATES_KEY, "env_steps_per_s"), self._rate_env_steps / elapsed, reduce="item")
        self.metrics.log_value((UPDATES_KEY, "updates_per_s"), self._rate_updates / elapsed, reduce="item")
