"""The TP loss on RLlib's Torch learners: `L = L_base + w * L_TP`, w from lambda_TP = `tp_coeff`.

`tp_coeff` is lambda_TP in the paper's units; `rl_tp.tp.units` turns it into the
weight w of the TP mean squared error in each learner's loss (lambda_TP on A3C's
summed loss, lambda_TP / 20 on the mean-reduced losses of IMPALA, APPO and PPO).

`TerminalPredictionLearnerMixin` goes in front of IMPALA's, APPO's or PPO's
Torch learner. It adds the TP term after the base loss is computed, logs the
TP diagnostics per module of each update (`rl_tp.tp.loss.TPStatistics`; A3C's
workers log them when they report their metrics), gives the learner
connector's TP piece its source of N, and keeps the tracker's window in the
Learner's checkpoint state so a restored run continues with the same N. With `tp_coeff == 0` it returns the
base loss object untouched: the baseline, bit for bit.
"""

from __future__ import annotations

import logging
from typing import Any

import ray
from ray.rllib.algorithms.appo.torch.appo_torch_learner import APPOTorchLearner
from ray.rllib.algorithms.impala.torch.impala_torch_learner import IMPALATorchLearner
from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner
from ray.rllib.core.columns import Columns

from rl_tp._seams.rllib import learner_connector
from rl_tp.tp.columns import TP_MASK, TP_PREDICTIONS, TP_TARGETS
from rl_tp.tp.loss import TPStatistics, tp_loss
from rl_tp.tp.targets import AddTerminalPredictionTargets
from rl_tp.tp.tracker import TrackerClient
from rl_tp.tp.units import tp_loss_weight

logger = logging.getLogger(__name__)

TRACKER_STATE_KEY = "tp_tracker"
CHECKPOINT_TIMEOUT_S = 60.0


class TerminalPredictionLearnerMixin:
    """Adds `w * L_TP` to the base learner's per-module loss, w = `tp_loss_weight(lambda_TP = tp_coeff)`."""

    def build(self) -> None:
        super().build()
        self._tp_client: TrackerClient | None = None
        self._tp_owns_tracker = False
        self._tp_pending_state: dict[str, Any] | None = None
        self._tp_statistics: dict[str, TPStatistics] = {}
        for piece in self._tp_connector_pieces():
            piece.clip = bool(self.config.learner_config_dict.get("tp_clip", True))

    def _tp_connector_pieces(self):
        pipeline = learner_connector(self)
        return [
            p
            for p in (pipeline.connectors if pipeline is not None else [])
            if isinstance(p, AddTerminalPredictionTargets)
        ]

    def fix_mean_episode_length(self, mean_length: float | None) -> None:
        """Make the TP targets `i / mean_length` from this fixed N instead of the run's tracker actor.

        For a learner used without a tracker (a test that checks targets against a known N, a
        benchmark that times one worker in-process): N is then exactly known and no actor runs.
        None masks every target out, as before any episode has ended.
        """
        for piece in self._tp_connector_pieces():
            piece.mean_length_source = lambda: mean_length

    def attach_tp_tracker(self, handle, owns_tracker: bool = False) -> None:
        """Point this Learner (and its TP connector piece) at the run's tracker actor.

        A Learner that `owns_tracker` (those of the algorithm's LearnerGroup) ends
        the tracker in `shutdown()`, so a stopped algorithm leaves no actor behind.
        """
        self._tp_client = TrackerClient(handle)
        self._tp_owns_tracker = owns_tracker
        for piece in self._tp_connector_pieces():
            piece.mean_length_source = self._tp_client.latest_mean
        if self._tp_pending_state is not None:
            self._restore_tracker(self._tp_pending_state)
            self._tp_pending_state = None

    def shutdown(self) -> None:
        if self._tp_owns_tracker and self._tp_client is not None:
            ray.kill(self._tp_client.handle, no_restart=True)
            self._tp_client = None
        super().shutdown()

    def compute_loss_for_module(self, *, module_id, config, batch, fwd_out):
        base_loss = super().compute_loss_for_module(module_id=module_id, config=config, batch=batch, fwd_out=fwd_out)
        tp_coeff = float(config.learner_config_dict.get("tp_coeff", 0.0))
        if tp_coeff == 0.0:
            return base_loss
        mask = batch[TP_MASK]
        if Columns.LOSS_MASK in batch:
            mask = mask * batch[Columns.LOSS_MASK].to(mask.dtype)
        loss = tp_loss(fwd_out[TP_PREDICTIONS], batch[TP_TARGETS], mask)
        self._tp_statistics.setdefault(module_id, TPStatistics()).observe(
            fwd_out[TP_PREDICTIONS], batch[TP_TARGETS], mask, loss
        )
        return base_loss + tp_loss_weight(self, config, tp_coeff) * loss

    log_tp_diagnostics_every_update = True
    """False where the learner's metrics are reduced less often than once per update (A3C's workers),
    which then call `log_tp_diagnostics` just before they reduce."""

    def after_gradient_based_update(self, *, timesteps: dict[str, Any]) -> None:
        """Close the update's TP statistics (not per minibatch) and, by default, log its diagnostics."""
        super().after_gradient_based_update(timesteps=timesteps)
        for statistics in self._tp_statistics.values():
            statistics.end_update()
        if self.log_tp_diagnostics_every_update:
            self.log_tp_diagnostics()

    def log_tp_diagnostics(self) -> None:
        """Log each module's TP diagnostics of its latest update (nothing for a module with no update since)."""
        for module_id, statistics in self._tp_statistics.items():
            stats = statistics.summarise()
            if stats is None:
                continue
            if self._tp_client is not None and self._tp_client.cached_mean is not None:
                stats["tp_episode_len_mean"] = self._tp_client.cached_mean
            self.metrics.log_dict(stats, key=module_id, window=1)

    def get_state(self, components=None, *, not_components=None, **kwargs):
        state = super().get_state(components, not_components=not_components, **kwargs)
        if self._tp_client is not None:
            state[TRACKER_STATE_KEY] = ray.get(self._tp_client.handle.get_state.remote(), timeout=CHECKPOINT_TIMEOUT_S)
        return state

    def set_state(self, state) -> None:
        super().set_state(state)
        if TRACKER_STATE_KEY in state:
            if self._tp_client is None:
                self._tp_pending_state = state[TRACKER_STATE_KEY]
            else:
                self._restore_tracker(state[TRACKER_STATE_KEY])

    def _restore_tracker(self, tracker_state: dict[str, Any]) -> None:
        handle = self._tp_client.handle
        ray.get(handle.set_state.remote(tracker_state), timeout=CHECKPOINT_TIMEOUT_S)
        self._tp_client.set_latest(ray.get(handle.mean.remote(), timeout=CHECKPOINT_TIMEOUT_S))


class TPIMPALATorchLearner(TerminalPredictionLearnerMixin, IMPALATorchLearner):
    """IMPALA-TP."""


class TPAPPOTorchLearner(TerminalPredictionLearnerMixin, APPOTorchLearner):
    """APPO-TP."""


class TPPPOTorchLearner(TerminalPredictionLearnerMixin, PPOTorchLearner):
    """PPO-TP."""


def with_tp_loss(learner_class: type) -> type:
    """Return `learner_class` extended with the TP loss (itself if it already has it)."""
    if issubclass(learner_class, TerminalPredictionLearnerMixin):
        return learner_class
    return type(f"TP{learner_class.__name__}", (TerminalPredictionLearnerMixin, learner_class), {})
