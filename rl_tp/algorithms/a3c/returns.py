"""n-step returns for A3C: `R_t = r_t + gamma * R_{t+1}`, bootstrapped at the rollout's end.

`n_step_returns` is the single definition (a plain function, easy to check by
hand). A worker's chunks reach the learner elongated by one artificial step
(`AddOneTsToEpisodesAndTruncate`) that holds each chunk's last observation, so
V(s_T) is the value the loss's own forward pass computes at that slot. The
returns are affine in it, `R_t = G_t + d_t * V(s_T)`, with `G_t` the
discounted rewards to the chunk's end and `d_t = gamma^(T-t)` (0 after a
terminal step): `AddNStepReturns`, a learner connector piece, writes `G_t`,
`d_t` and the batch position of each step's slot, and `value_targets` turns
them into the returns from the loss's values, so no separate value pass over
the batch is needed. Bootstrap rules: zero after a terminal step, V(s_T) after
a truncation (time limit or the end of the rollout fragment). The slot's own
target is V(s_T) itself (it is masked out of the loss). Unlike RLlib's GAE
piece, nothing is normalised.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from ray.rllib.connectors.common.numpy_to_tensor import NumpyToTensor
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.apis.value_function_api import ValueFunctionAPI
from ray.rllib.utils.numpy import convert_to_numpy
from ray.rllib.utils.postprocessing.zero_padding import split_and_zero_pad_n_episodes, unpad_data_if_necessary
from ray.rllib.utils.typing import EpisodeType

REWARD_SUMS = "n_step_reward_sums"
"""`G_t`: discounted rewards from step t to its chunk's end (no bootstrap)."""
BOOTSTRAP_DISCOUNTS = "n_step_bootstrap_discounts"
"""`d_t`: the weight of V(s_T) in step t's return (0 after a terminal step)."""
BOOTSTRAP_INDEX = "n_step_bootstrap_index"
"""Flat position, in the batch's value tensor, of step t's bootstrap slot."""


def n_step_returns(rewards: np.ndarray, bootstrap_value: float, gamma: float) -> np.ndarray:
    """Discounted returns of one rollout: `R_t = r_t + gamma * R_{t+1}`, `R_T = bootstrap_value`.

    `bootstrap_value` is 0.0 when the rollout ended in a terminal state and
    V(s_T) otherwise (time-limit truncation or the end of the `t_max` fragment).
    """
    returns = np.zeros(len(rewards), dtype=np.float32)
    running = float(bootstrap_value)
    for t in reversed(range(len(rewards))):
        running = float(rewards[t]) + gamma * running
        returns[t] = running
    return returns


def affine_returns_for_elongated_chunks(
    rewards: np.ndarray, terminateds: np.ndarray, lengths: list[int], gamma: float
) -> tuple[np.ndarray, np.ndarray]:
    """`(G, d)` with `n_step_returns(chunk, V(s_T)) == G + d * V(s_T)` for consecutive elongated chunks.

    Each chunk's last entry is its artificial bootstrap slot; the entry before
    it carries the chunk's `terminated` flag. The slot's own entry gets G = 0,
    d = 1 (its target is V(s_T) itself).
    """
    sums, discounts, start = [], [], 0
    for length in lengths:
        last_real, slot = start + length - 2, start + length - 1
        sums.append(n_step_returns(rewards[start:slot], 0.0, gamma))
        steps_to_slot = np.arange(slot - start, 0, -1, dtype=np.float32)
        discounts.append(
            np.zeros(slot - start, np.float32) if terminateds[last_real] else (gamma**steps_to_slot).astype(np.float32)
        )
        sums.append(np.zeros(1, np.float32))
        discounts.append(np.ones(1, np.float32))
        start += length
    if not sums:
        return np.zeros(0, np.float32), np.zeros(0, np.float32)
    return np.concatenate(sums), np.concatenate(discounts)


def bootstrap_slot_indices(lengths: list[int], max_seq_len: int | None = None) -> np.ndarray:
    """For every entry of every chunk, the flat batch position of its chunk's slot.

    Feed-forward batches concatenate the chunks; recurrent ones zero-pad each
    chunk to a multiple of `max_seq_len` rows of `max_seq_len` steps.
    """
    out, offset = [], 0
    for length in lengths:
        out.append(np.full(length, offset + length - 1, dtype=np.int64))
        offset += length if max_seq_len is None else -(-length // max_seq_len) * max_seq_len
    return np.concatenate(out) if out else np.zeros(0, np.int64)


def value_targets(batch: dict[str, Any], values: torch.Tensor) -> torch.Tensor:
    """The n-step returns of every step, `G + d * V(slot)`, from the loss's own (detached) values."""
    slot_values = values.detach().reshape(-1)[batch[BOOTSTRAP_INDEX].reshape(-1)].reshape(values.shape)
    return batch[REWARD_SUMS] + batch[BOOTSTRAP_DISCOUNTS] * slot_values


class AddNStepReturns(ConnectorV2):
    """Learner connector piece writing `G`, `d` and the slot positions that `value_targets` reads."""

    def __init__(self, input_observation_space=None, input_action_space=None, *, gamma: float, **kwargs):
        super().__init__(input_observation_space, input_action_space, **kwargs)
        self.gamma = gamma
        self._to_tensor = None

    def __call__(self, *, rl_module, episodes: list[EpisodeType], batch: dict[str, Any], **kwargs) -> Any:
        sa_episodes = list(self.single_agent_episode_iterator(episodes, agents_that_stepped_only=False))
        device = None
        columns_per_module = {}
        for module_id, module_batch in batch.items():
            module = rl_module[module_id]
            if not isinstance(module, ValueFunctionAPI):
                continue
            device = module_batch[Columns.REWARDS].device if torch.is_tensor(module_batch[Columns.REWARDS]) else None
            lengths = [len(e) for e in sa_episodes if e.module_id in (None, module_id)]

            def flat(column, lengths=lengths, module_batch=module_batch):
                return unpad_data_if_necessary(lengths, convert_to_numpy(module_batch[column]))

            sums, discounts = affine_returns_for_elongated_chunks(
                flat(Columns.REWARDS), flat(Columns.TERMINATEDS), lengths, self.gamma
            )
            max_seq_len = module.model_config["max_seq_len"] if module.is_stateful() else None
            columns = {
                REWARD_SUMS: sums,
                BOOTSTRAP_DISCOUNTS: discounts,
                BOOTSTRAP_INDEX: bootstrap_slot_indices(lengths, max_seq_len),
            }
            if max_seq_len is not None:
                columns = {
                    name: np.stack(
                        split_and_zero_pad_n_episodes(data, episode_lens=lengths, max_seq_len=max_seq_len), axis=0
                    )
                    for name, data in columns.items()
                }
            columns_per_module[module_id] = columns

        if self._to_tensor is None:
            self._to_tensor = NumpyToTensor(as_learner_connector=True, device=device)
        tensors = self._to_tensor(rl_module=rl_module, batch=columns_per_module, episodes=episodes)
        for module_id, columns in tensors.items():
            batch[module_id].update(columns)
        return batch
