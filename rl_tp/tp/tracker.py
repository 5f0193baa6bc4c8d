"""The running episode-length counter: one Ray actor per algorithm instance.

EnvRunners report completed episode lengths to it (batched, once per
`sample()` call) and Learners ask it for N. It is a separate actor so N is
pooled over every worker of a run, and one per algorithm instance so parallel
Tune trials never share a count. `TrackerClient` is the caller's side: it
fires reports without waiting and answers N from its last reply while keeping
at most one request in flight, asked at most every `POLL_INTERVAL_S`, so
neither sampling nor learning ever blocks on the tracker, and a fast learner
(an A3C worker on CartPole makes ~100 updates a second) does not keep the
tracker's process busy answering a figure that moves slowly.
"""

from __future__ import annotations

import logging
import time
import uuid
from typing import Any

import ray
from ray.exceptions import RayActorError, RayTaskError

from rl_tp.tp.estimators import make_estimator

logger = logging.getLogger(__name__)

TRACKER_NAME_PREFIX = "tp_tracker_"

POLL_INTERVAL_S = 0.1
"""Shortest time between two of a client's requests for N: N lags the tracker by at most this plus a round trip."""


@ray.remote(num_cpus=0, max_restarts=-1, max_task_retries=-1)
class EpisodeLengthTracker:
    """Pools completed episode lengths from all EnvRunners of one run and answers N."""

    def __init__(self, estimator: str = "mean", window: int = 100, ema_decay: float = 0.99) -> None:
        self._estimator = make_estimator(estimator, window, ema_decay)

    def report(self, lengths: list[int]) -> None:
        self._estimator.add(lengths)

    def mean(self) -> float | None:
        return self._estimator.value()

    def num_reported(self) -> int:
        return self._estimator.total_reported

    def get_state(self) -> dict[str, Any]:
        return self._estimator.get_state()

    def set_state(self, state: dict[str, Any]) -> None:
        self._estimator.set_state(state)


def tracker_name(trial_name: str | None) -> str:
    """Dashboard-friendly actor name: `tp_tracker_<trial>` (a random id outside Tune)."""
    if not trial_name or trial_name == "default":
        trial_name = uuid.uuid4().hex[:8]
    return TRACKER_NAME_PREFIX + trial_name


def create_tracker(name: str, estimator: str, window: int, ema_decay: float) -> ray.actor.ActorHandle:
    """Start the tracker actor under `name` (suffixed if a stale actor holds the name)."""
    try:
        return EpisodeLengthTracker.options(name=name).remote(estimator, window, ema_decay)
    except ValueError:  # The name is taken, e.g. by a trial's earlier attempt in this job.
        return EpisodeLengthTracker.options(name=f"{name}_{uuid.uuid4().hex[:6]}").remote(estimator, window, ema_decay)


class TrackerClient:
    """Non-blocking access to an `EpisodeLengthTracker` from an EnvRunner or a Learner."""

    def __init__(self, handle: ray.actor.ActorHandle) -> None:
        self.handle = handle
        self._pending: ray.ObjectRef | None = None
        self._latest: float | None = None
        self._requested_at = -float("inf")

    def report(self, lengths: list[int]) -> None:
        """Send completed episode lengths; fire and forget."""
        if lengths:
            self.handle.report.remote(list(lengths))

    def latest_mean(self) -> float | None:
        """Return the most recent N answered by the tracker, never waiting for it.

        At most every `POLL_INTERVAL_S`: collects the reply to the request in
        flight if it has arrived, then sends the next one. A tracker that died
        and restarted answers None until it has data again, so targets are
        masked rather than computed from a stale N.
        """
        now = time.perf_counter()
        if now - self._requested_at < POLL_INTERVAL_S:
            return self._latest
        if self._pending is not None:
            ready, _ = ray.wait([self._pending], timeout=0)
            if not ready:
                return self._latest
            try:
                self._latest = ray.get(self._pending)
            except (RayActorError, RayTaskError) as error:
                logger.warning("TP tracker did not answer (%s); TP targets are masked until it does.", error)
                self._latest = None
        self._pending = self.handle.mean.remote()
        self._requested_at = now
        return self._latest

    @property
    def cached_mean(self) -> float | None:
        """The last N received, without polling."""
        return self._latest

    def set_latest(self, value: float | None) -> None:
        """Overwrite the cached N (after restoring the tracker from a checkpoint)."""
        self._latest = value
        self._pending = None
        self._requested_at = -float("inf")
