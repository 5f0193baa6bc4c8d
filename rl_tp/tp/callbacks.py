"""RLlib callbacks that wire the episode-length tracker into a run.

On the driver, `on_algorithm_init` starts the run's tracker actor and hands it
to every EnvRunner and Learner; `on_env_runners_recreated` hands it to
EnvRunners that were restarted after a crash. On the EnvRunners,
`on_episode_end` buffers completed lengths and `on_sample_end` reports them
once per `sample()` call. Evaluation EnvRunners do not report: greedy
evaluation episodes are not the training distribution that N describes.
After the first training iteration, `on_train_result` logs one warning if no
episode has finished yet (N unknown, TP targets masked, TP inactive).
"""

from __future__ import annotations

import logging

import ray
from ray.exceptions import RayError
from ray.rllib.callbacks.callbacks import RLlibCallback

from rl_tp.tp.tracker import TrackerClient, create_tracker, tracker_name

TRACKER_ATTR = "_rl_tp_tracker"
"""Attribute under which an EnvRunner holds its `TrackerClient`."""

MAX_BUFFERED = 10_000

INACTIVE_CHECKED_ATTR = "_rl_tp_inactive_checked"
INACTIVE_WARNING = (
    "Terminal Prediction is inactive: no episode has finished yet, so N is unknown and TP targets are masked "
    "(TP adds no loss and this run trains as the baseline until an episode ends). "
    "If the environment's episodes never end, give it a time limit (e.g. gymnasium's max_episode_steps)."
)
"""Logged once per algorithm instance, after its first training iteration, if N is still unknown."""
TRACKER_QUERY_TIMEOUT_S = 10.0

logger = logging.getLogger(__name__)


def attach_tracker_to_env_runner(env_runner, handle) -> None:
    setattr(env_runner, TRACKER_ATTR, TrackerClient(handle))


def env_runner_tracker(env_runner) -> TrackerClient | None:
    """The EnvRunner's `TrackerClient`, or None before the driver pushed one."""
    return getattr(env_runner, TRACKER_ATTR, None)


def episode_length(episode) -> int:
    """Env steps of a completed episode since reset, across all its chunks."""
    # SingleAgentEpisode.t counts env steps since reset, across chunks.
    return int(getattr(episode, "env_t", None) or episode.t)


class TerminalPredictionCallback(RLlibCallback):
    """Feeds completed episode lengths to the run's tracker and wires it up."""

    def __init__(self) -> None:
        super().__init__()
        self._buffer: list[int] = []

    def on_algorithm_init(self, *, algorithm, metrics_logger=None, **kwargs) -> None:
        options = algorithm.config.learner_config_dict
        name = tracker_name(getattr(algorithm, "trial_name", None))
        handle = create_tracker(name, options["tp_estimator"], options["tp_window"], options["tp_ema_decay"])
        algorithm._rl_tp_tracker = handle
        algorithm.env_runner_group.foreach_env_runner(
            lambda env_runner: attach_tracker_to_env_runner(env_runner, handle), local_env_runner=True
        )
        learner_group = getattr(algorithm, "learner_group", None)
        if learner_group is not None:
            learner_group.foreach_learner(lambda learner: learner.attach_tp_tracker(handle, owns_tracker=True))

    def on_train_result(self, *, algorithm, result=None, **kwargs) -> None:
        """After the first iteration, warn once if no training episode has finished (N unknown)."""
        if getattr(algorithm, INACTIVE_CHECKED_ATTR, False):
            return
        setattr(algorithm, INACTIVE_CHECKED_ATTR, True)
        handle = getattr(algorithm, "_rl_tp_tracker", None)
        if handle is None or not float(algorithm.config.learner_config_dict.get("tp_coeff", 0.0)) > 0.0:
            return
        # RLlib's own episode count guards against reports still on their way to the tracker.
        episodes = ((result or {}).get("env_runners") or {}).get("num_episodes_lifetime") or 0
        try:
            reported = ray.get(handle.num_reported.remote(), timeout=TRACKER_QUERY_TIMEOUT_S)
        except RayError:
            return  # The tracker is restarting; its own warning path (TrackerClient) covers that.
        if reported == 0 and not episodes:
            logger.warning(INACTIVE_WARNING)

    def on_env_runners_recreated(
        self, *, algorithm, env_runner_group, env_runner_indices, is_evaluation, **kwargs
    ) -> None:
        if is_evaluation:
            return
        handle = algorithm._rl_tp_tracker
        env_runner_group.foreach_env_runner(
            lambda env_runner: attach_tracker_to_env_runner(env_runner, handle),
            remote_worker_ids=env_runner_indices,
            local_env_runner=False,
        )

    def on_episode_end(self, *, episode, env_runner=None, **kwargs) -> None:
        if env_runner is None or env_runner.config.in_evaluation:
            return
        self._buffer.append(episode_length(episode))
        del self._buffer[:-MAX_BUFFERED]

    def on_sample_end(self, *, env_runner=None, **kwargs) -> None:
        client = env_runner_tracker(env_runner) if env_runner is not None else None
        if client is not None and self._buffer:
            client.report(self._buffer)
            self._buffer = []
