"""n-step returns for A3C: `R_t = r_t + gamma * R_{t+1}`, bootstrapped at the rollout's end.

`n_step_returns` is the single definition (a plain function, easy to check by
hand). `AddNStepReturns` is the learner connector piece that applies it to a
worker's `t_max`-step episode chunks. It expects the chunks to have been
elongated by one artificial step (`AddOneTsToEpisodesAndTruncate`), so one
value-function pass over the batch yields both V(s_t) and the bootstrap value
V(s_T); the artificial step is masked out of the loss. Bootstrap rules: zero
after a terminal step, V(s_T) after a truncation (time limit or the end of the
rollout fragment). Unlike RLlib's GAE piece, nothing is normalised.
"""

from __future__ import annotations

from typing import Any, Dict, List

import numpy as np
import torch
from ray.rllib.connectors.common.numpy_to_tensor import NumpyToTensor
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.apis.value_function_api import ValueFunctionAPI
from ray.rllib.evaluation.postprocessing import Postprocessing
from ray.rllib.utils.numpy import convert_to_numpy
from ray.rllib.utils.postprocessing.zero_padding import split_and_zero_pad_n_episodes, unpad_data_if_necessary
from ray.rllib.utils.typing import EpisodeType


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


def returns_for_elongated_chunks(
    rewards: np.ndarray, values: np.ndarray, terminateds: np.ndarray, lengths: List[int], gamma: float
) -> np.ndarray:
    """`n_step_returns` for consecutive chunks laid out by `AddOneTsToEpisodesAndTruncate`.

    Each chunk's last entry is its artificial bootstrap slot (value V(s_T)); the
    entry before it carries the chunk's `terminated` flag. The slot's own entry
    gets V(s_T) (it is masked out of the loss).
    """
    out, start = [], 0
    for length in lengths:
        last_real, slot = start + length - 2, start + length - 1
        bootstrap = 0.0 if terminateds[last_real] else float(values[slot])
        out.append(n_step_returns(rewards[start:slot], bootstrap, gamma))
        out.append(np.array([values[slot]], dtype=np.float32))
        start += length
    return np.concatenate(out) if out else np.zeros(0, dtype=np.float32)


class AddNStepReturns(ConnectorV2):
    """Learner connector piece writing `Postprocessing.VALUE_TARGETS` (the n-step returns)."""

    def __init__(self, input_observation_space=None, input_action_space=None, *, gamma: float, **kwargs):
        super().__init__(input_observation_space, input_action_space, **kwargs)
        self.gamma = gamma
        self._to_tensor = None

    def __call__(self, *, rl_module, episodes: List[EpisodeType], batch: Dict[str, Any], **kwargs) -> Any:
        sa_episodes = list(self.single_agent_episode_iterator(episodes, agents_that_stepped_only=False))
        device = None
        targets_per_module = {}
        for module_id, module_batch in batch.items():
            module = rl_module[module_id]
            if not isinstance(module, ValueFunctionAPI):
                continue
            with torch.no_grad():
                values = module.compute_values(module_batch)
            device = values.device
            lengths = [len(e) for e in sa_episodes if e.module_id in (None, module_id)]

            def flat(column):
                return unpad_data_if_necessary(lengths, convert_to_numpy(module_batch[column]))

            returns = returns_for_elongated_chunks(
                flat(Columns.REWARDS),
                unpad_data_if_necessary(lengths, convert_to_numpy(values)),
                flat(Columns.TERMINATEDS),
                lengths,
                self.gamma,
            )
            if module.is_stateful():
                returns = np.stack(
                    split_and_zero_pad_n_episodes(returns, episode_lens=lengths, max_seq_len=module.model_config["max_seq_len"]),
                    axis=0,
                )
            targets_per_module[module_id] = {Postprocessing.VALUE_TARGETS: returns}

        if self._to_tensor is None:
            self._to_tensor = NumpyToTensor(as_learner_connector=True, device=device)
        tensors = self._to_tensor(rl_module=rl_module, batch=targets_per_module, episodes=episodes)
        for module_id, columns in tensors.items():
            batch[module_id].update(columns)
        return batch

