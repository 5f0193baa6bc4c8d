"""Terminal Prediction targets: `y_i = min(1, i / N)` for the i-th step of an episode.

The paper's trick is that N is the running mean length of recently completed
episodes rather than the length of the current one, so targets exist as soon
as a step is taken instead of only when its episode ends. The pure function
`tp_targets` is the single definition of the target; the learner connector
`AddTerminalPredictionTargets` applies it to RLlib episodes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core.rl_module.rl_module import RLModule
from ray.rllib.utils.typing import EpisodeType

from rl_tp.tp.columns import TP_MASK, TP_TARGETS


def tp_targets(
    step_index: np.ndarray,
    mean_episode_length: float | None,
    clip: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Return `(targets, mask)` for steps with the given indices since reset.

    Args:
        step_index: Index of each step within its whole episode (0 at reset).
        mean_episode_length: N, the running mean of completed episode lengths,
            or None while no episode has finished yet.
        clip: Clip targets at 1 (the paper's sigmoid head cannot exceed 1).
            Without clipping, steps beyond N get targets above 1.

    Returns:
        float32 targets and a float32 mask of the same shape; the mask is all
        zero (and the targets zero) while N is unknown, so TP adds no loss.
    """
    index = np.asarray(step_index, dtype=np.float32)
    if mean_episode_length is None or not np.isfinite(mean_episode_length) or mean_episode_length <= 0:
        return np.zeros_like(index), np.zeros_like(index)
    targets = index / np.float32(mean_episode_length)
    if clip:
        targets = np.minimum(targets, np.float32(1.0))
    return targets.astype(np.float32), np.ones_like(index)


class AddTerminalPredictionTargets(ConnectorV2):
    """Learner connector piece that writes the `tp_targets` and `tp_mask` columns.

    Every step of an episode chunk gets its index within the whole episode,
    `sa_episode.t_started + j`, so chunks that began in an earlier rollout
    fragment are indexed correctly. N comes from `mean_length_source`, a
    zero-argument callable that must never block (the Learner attaches a
    `TrackerClient.latest_mean`); until one is attached the mask is zero.
    """

    def __init__(self, input_observation_space=None, input_action_space=None, *, clip: bool = True, **kwargs):
        super().__init__(input_observation_space, input_action_space, **kwargs)
        self.clip = clip
        self.mean_length_source: Callable[[], float | None] | None = None

    def __call__(
        self,
        *,
        rl_module: RLModule,
        batch: dict[str, Any],
        episodes: list[EpisodeType],
        explore: bool | None = None,
        shared_data: dict | None = None,
        **kwargs,
    ) -> Any:
        mean_length = self.mean_length_source() if self.mean_length_source else None
        for sa_episode in self.single_agent_episode_iterator(episodes, agents_that_stepped_only=False):
            n = len(sa_episode)
            targets, mask = tp_targets(
                np.arange(sa_episode.t_started, sa_episode.t_started + n), mean_length, self.clip
            )
            self.add_n_batch_items(
                batch, TP_TARGETS, items_to_add=targets, num_items=n, single_agent_episode=sa_episode
            )
            self.add_n_batch_items(batch, TP_MASK, items_to_add=mask, num_items=n, single_agent_episode=sa_episode)
        return batch
