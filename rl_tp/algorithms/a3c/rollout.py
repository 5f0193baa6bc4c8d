"""A worker's `t_max`-step rollout over K environments, kept in numpy arrays and cut into episode chunks.

The lean sampler (`A3CEnvRunner`) writes one row per lockstep (the K
observations, actions, rewards and done flags, and the recurrent state after
the step where the module has one) into preallocated arrays instead of
growing one `SingleAgentEpisode` per environment step by step. At the end of
the rollout `RolloutBuffer.chunks` cuts every environment's column into the
episode chunks RLlib's learner connector expects (one chunk per episode piece,
numpy data, continuation chunks carrying a one-step lookback so recurrent
states and step indices line up), built in one constructor call each.

Gymnasium's vector envs reset a finished sub-environment on the *next*
`step()` call ("next-step" autoreset): that call ignores its action and
returns the reset observation with zero reward. Such a step is recorded as a
reset, not as an env step, so an environment whose episode ends inside a
rollout spends one lockstep on its reset; as in RLlib's own sampler, the
rollout goes on until the K environments took `t_max * K` env steps between
them.
"""

from __future__ import annotations

import dataclasses
import time
import uuid
from typing import Any

import gymnasium as gym
import numpy as np
import tree
from ray.rllib.core.columns import Columns
from ray.rllib.env.single_agent_episode import SingleAgentEpisode


@dataclasses.dataclass
class LastStep:
    """An env's most recent real step: the lookback a continuation chunk starts with."""

    observation: Any
    action: Any
    reward: float
    state_out: Any  # None for stateless modules


@dataclasses.dataclass
class OngoingEpisode:
    """What one environment's unfinished episode carries from one rollout into the next."""

    id_: str = dataclasses.field(default_factory=lambda: uuid.uuid4().hex)
    t: int = 0  # env steps since reset
    episode_return: float = 0.0
    start_time: float = dataclasses.field(default_factory=time.perf_counter)
    last_step: LastStep | None = None
    earlier_chunks: list[SingleAgentEpisode] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class Segment:
    """Rows `start .. end-1` of one env's column: one episode piece (`start` indexes its first observation)."""

    env_index: int
    start: int
    end: int
    episode: OngoingEpisode
    t_started: int
    terminated: bool = False
    truncated: bool = False
    final_info: dict | None = None  # the env's info of the episode's last step, once it ended here


class RolloutBuffer:
    """Preallocated arrays for up to `max_rows` locksteps of K environments (row t: lockstep t)."""

    def __init__(
        self,
        max_rows: int,
        observations: np.ndarray,
        observation_space: gym.Space,
        action_space: gym.Space,
        state: Any = None,
    ) -> None:
        num_envs = observations.shape[0]
        self.observation_space = observation_space
        self.action_space = action_space
        self.observations = np.empty((max_rows + 1,) + observations.shape, dtype=observations.dtype)
        self.observations[0] = observations
        self.actions = np.empty((max_rows, num_envs) + action_space.shape, dtype=action_space.dtype)
        self.rewards = np.zeros((max_rows, num_envs), dtype=np.float32)
        self.state_outs = (
            None if state is None else tree.map_structure(lambda s: np.empty((max_rows,) + s.shape, s.dtype), state)
        )

    def record(
        self, t: int, actions: np.ndarray, rewards: np.ndarray, next_observations: np.ndarray, state_out: Any
    ) -> None:
        """Row `t`: the actions taken, the rewards they earned, the observations they led to."""
        self.actions[t] = actions
        self.rewards[t] = rewards
        self.observations[t + 1] = next_observations
        if self.state_outs is not None:
            tree.map_structure(lambda buffer, s: buffer.__setitem__(t, s), self.state_outs, state_out)

    def last_step(self, env_index: int, row: int) -> LastStep:
        return LastStep(
            observation=self.observations[row, env_index],
            action=self.actions[row, env_index],
            reward=float(self.rewards[row, env_index]),
            state_out=None
            if self.state_outs is None
            else tree.map_structure(lambda buffer: buffer[row, env_index], self.state_outs),
        )

    def chunk(self, segment: Segment) -> SingleAgentEpisode:
        """The `SingleAgentEpisode` chunk of `segment` (numpy data; a one-step lookback if it continues an episode)."""
        k, s, e = segment.env_index, segment.start, segment.end
        observations = self.observations[s : e + 1, k]
        actions = self.actions[s:e, k]
        rewards = self.rewards[s:e, k]
        state_outs = self._state_outs(k, s, e)
        lookback = segment.episode.last_step if segment.t_started > 0 else None
        if lookback is not None:
            observations = np.concatenate([lookback.observation[None], observations])
            actions = np.concatenate([np.asarray(lookback.action)[None], actions])
            rewards = np.concatenate([np.float32([lookback.reward]), rewards])
            if state_outs is not None:
                state_outs = tree.map_structure(
                    lambda prev, now: np.concatenate([prev[None], now]), lookback.state_out, state_outs
                )
        extra = {} if state_outs is None else {Columns.STATE_OUT: state_outs}
        # Per-step infos are not kept (they cost a dict per step); only an ended episode's last step gets
        # its real info, which is where an env says how the episode ended (Mini Pommerman: who won).
        infos = [{} for _ in range(len(observations))]
        if segment.final_info is not None:
            infos[-1] = segment.final_info
        return SingleAgentEpisode(
            id_=segment.episode.id_,
            observations=observations,
            observation_space=self.observation_space,
            infos=infos,
            actions=actions,
            action_space=self.action_space,
            rewards=rewards,
            terminated=segment.terminated,
            truncated=segment.truncated,
            extra_model_outputs=extra,
            t_started=segment.t_started,
            len_lookback_buffer=0 if lookback is None else 1,
        )

    def _state_outs(self, env_index: int, start: int, end: int) -> Any:
        if self.state_outs is None:
            return None
        return tree.map_structure(lambda buffer: buffer[start:end, env_index], self.state_outs)
