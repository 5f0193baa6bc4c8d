"""`A3CEnvRunner`: one of the paper's actor-learners, as an RLlib EnvRunner.

Besides sampling, each worker holds a full local copy of the network inside
its own Learner (same class and loss as the central one) and turns each
`t_max`-step rollout into gradients, so only gradients travel to the driver
and only weights travel back. The EnvRunner samples with that Learner's
module, so acting and differentiating always use the same, possibly slightly
stale, weights, as in the paper. The driver-side EnvRunner (no env) never
samples and keeps RLlib's plain inference module.
"""

from __future__ import annotations

import copy
import time
from typing import Any, Dict, Optional

import torch
from ray.rllib.core import DEFAULT_MODULE_ID
from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

from rl_tp.tp.callbacks import env_runner_tracker


class A3CEnvRunner(SingleAgentEnvRunner):
    """Samples `t_max` steps and returns the A3C gradients of that rollout."""

    def make_module(self) -> None:
        self.gradient_learner = None
        self._tracker_attached = None
        if self.env is None:
            super().make_module()
            return
        if self.config.num_torch_threads:
            torch.set_num_threads(self.config.num_torch_threads)
        module_spec = self.config.get_multi_rl_module_spec(
            env=self.env.unwrapped, spaces=self.get_spaces(), inference_only=False
        )
        self.gradient_learner = self.config.learner_class(config=self.config, module_spec=module_spec)
        self.gradient_learner.build()
        self.module = self.gradient_learner.module[DEFAULT_MODULE_ID]

    def set_module_weights(self, weights: Dict[str, Any], weights_version: int) -> None:
        """Load the central learner's weights (all modules, numpy) and remember their version."""
        self.gradient_learner.module.set_state(weights)
        self._weights_seq_no = weights_version

    def sample_and_compute_gradients(
        self, weights: Optional[Dict[str, Any]] = None, weights_version: int = 0
    ) -> Dict[str, Any]:
        """One A3C worker step: (take new weights,) sample `t_max` steps, compute gradients.

        Returns the gradients keyed by parameter name, the metadata the driver
        records per update (worker index, weights version used, env steps,
        episode chunks) and this worker's EnvRunner and Learner metrics.
        """
        if weights is not None:
            self.set_module_weights(weights, weights_version)
        self._attach_tracker_to_learner()
        start = time.perf_counter()
        episodes = self.sample()
        sampled = time.perf_counter()
        chunks = [(str(e.id_), int(e.t_started), len(e), bool(e.is_done)) for e in episodes]
        env_runner_metrics = self.get_metrics()
        # The learner connector elongates episodes in place; the EnvRunner keeps
        # references to these chunks for its episode metrics, so it gets copies.
        gradients = self.gradient_learner.compute_gradients_from_episodes(copy.deepcopy(episodes))
        return {
            "gradients": gradients,
            "worker_index": self.worker_index,
            "weights_version": self._weights_seq_no,
            "env_steps": sum(length for _, _, length, _ in chunks),
            "episode_chunks": chunks,
            "sample_s": sampled - start,
            "gradient_s": time.perf_counter() - sampled,
            "env_runner_metrics": env_runner_metrics,
            "learner_metrics": self.gradient_learner.metrics.reduce(),
        }

    def _attach_tracker_to_learner(self) -> None:
        # With TP on, the driver pushes the run's episode-length tracker to every
        # EnvRunner (rl_tp.tp.callbacks); the local Learner's TP targets need it too.
        client = env_runner_tracker(self)
        if client is None or client is self._tracker_attached or not hasattr(self.gradient_learner, "attach_tp_tracker"):
            return
        self.gradient_learner.attach_tp_tracker(client.handle)
        self._tracker_attached = client
