"""`A3CEnvRunner`: an A3C actor-learner that steps K environments in lockstep and returns gradients.

Besides sampling, each worker holds a full local copy of the network inside
its own Learner (same class and loss as the central one) and turns each
`t_max`-step rollout into gradients, so only gradients travel to the driver
and only weights travel back. The worker samples with that Learner's module,
so acting and differentiating always use the same, possibly slightly stale,
weights, as in the paper.

Sampling is lean: one batched forward pass over the K current observations
per lockstep, actions drawn from the module's exploration distribution, and
the rollout written into preallocated numpy arrays (`rollout.RolloutBuffer`).
RLlib's per-step machinery (env-to-module and module-to-env connector
pipelines, one `SingleAgentEpisode.add_env_step` per env and step, per-step
episode callbacks) is not run; the episode chunks the learner connector
needs are cut from the arrays once per rollout. Infos are not kept per step:
a chunk's infos are empty except where its episode ended, whose last info is
the env's real final one (how `EpisodeRecorder` learns who won a game). What
stays RLlib's: the vector env (`make_env`), env-step fault handling, the learner connector
(n-step returns, TP targets), RLlib's sampling and episode metrics, and the
`on_episode_end` / `on_sample_end` callbacks. Evaluation EnvRunners and the
driver-side EnvRunner keep RLlib's own `sample()`.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import torch
import tree
from ray.rllib.callbacks.utils import make_callback
from ray.rllib.core import DEFAULT_MODULE_ID
from ray.rllib.core.columns import Columns
from ray.rllib.env.env_runner import ENV_STEP_FAILURE
from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner
from ray.rllib.env.single_agent_episode import SingleAgentEpisode
from ray.rllib.utils.annotations import override
from ray.rllib.utils.spaces.space_utils import clip_action, unsquash_action

from rl_tp._seams.rllib import (
    callback_objects,
    count_sampled,
    env_runner_seed,
    env_step_function,
    exploration_forward,
    log_episode_metrics,
    request_initial_reset,
    reset_envs,
    set_weights_seq_no,
    weights_seq_no,
)
from rl_tp.algorithms.a3c.hogwild import SharedTraining, SharedTrainingSpec, WorkerOptimizers
from rl_tp.algorithms.a3c.rollout import OngoingEpisode, RolloutBuffer, Segment
from rl_tp.tp.callbacks import env_runner_tracker


def convolutions_are_1d(module: torch.nn.Module) -> bool:
    """Whether `module` has convolutions and all are 1-D: such a network samples faster without oneDNN.

    Measured on this project's 2-core machine (benchmarks/RESULTS.md, session 18): at a batch of
    K = 8 envs the exploration forward pass of `paper_bipedal` (4 x Conv1d + LSTM) took 1.4-1.9 ms
    on PyTorch's own kernels and 2.0-2.4 ms on oneDNN's, while 2-D networks went the other way
    (`paper_pommerman` 2.0-2.5 vs 1.6-1.9 ms, `paper_atari` 62-88 vs 25-35 ms). Training keeps
    oneDNN: its backward pass is several times faster there.
    """
    convolutions = [m for m in module.modules() if isinstance(m, (torch.nn.Conv1d, torch.nn.Conv2d, torch.nn.Conv3d))]
    return bool(convolutions) and all(isinstance(m, torch.nn.Conv1d) for m in convolutions)


@contextlib.contextmanager
def onednn_off() -> Iterator[None]:
    """PyTorch's own CPU kernels instead of oneDNN's inside the block; the setting is restored after it.

    Not `torch.backends.mkldnn.flags(enabled=False)`: that also sets oneDNN's TF32 and precision flags,
    each set a deprecation warning, on every rollout."""
    enabled = torch.backends.mkldnn.enabled
    torch.backends.mkldnn.enabled = False
    try:
        yield
    finally:
        torch.backends.mkldnn.enabled = enabled


class A3CEnvRunner(SingleAgentEnvRunner):
    """Samples `t_max` locksteps of K envs and returns the A3C gradients of that rollout."""

    @override(SingleAgentEnvRunner)
    def make_module(self) -> None:
        self.gradient_learner = None
        self._shared_optimizers: WorkerOptimizers | None = None
        self._tracker_attached = None
        self._last_metrics_report = -float("inf")
        self._observations: np.ndarray | None = None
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
        # `forward_exploration` minus its per-call eval()/train() walk over every submodule (11% of
        # a K=1 worker's time in the profile): `_try_rollout` puts the module in eval mode once.
        self._explore = exploration_forward(self.module)
        self._sample_without_onednn = convolutions_are_1d(self.module)
        self._action_dist_cls = self.module.get_exploration_action_dist_cls()
        self._initial_state = (
            tree.map_structure(lambda s: s.detach().cpu().numpy(), self.module.get_initial_state())
            if self.module.is_stateful()
            else None
        )

    @override(SingleAgentEnvRunner)
    def make_env(self) -> None:
        super().make_env()
        self._observations = None  # A new env starts every episode afresh,
        self._seed_next_reset = True  # seeded on its first reset, as RLlib's sampler does.

    def set_module_weights(self, weights: dict[str, Any], weights_version: int) -> None:
        """Load the central learner's weights (all modules, numpy) and remember their version."""
        self.gradient_learner.module.set_state(weights)
        set_weights_seq_no(self, weights_version)

    def sample_and_compute_gradients(
        self, weights: dict[str, Any] | None = None, weights_version: int = 0
    ) -> dict[str, Any]:
        """One A3C worker step: (take new weights,) sample `t_max` locksteps of K envs, compute gradients.

        Returns the gradients keyed by parameter name, the metadata the driver
        records per update (worker index, weights version used, env steps,
        episode chunks) and this worker's EnvRunner and Learner metrics, or None
        for both if the worker reported them less than `metrics_report_interval_s` ago.
        """
        if weights is not None:
            self.set_module_weights(weights, weights_version)
        self._attach_tracker_to_learner()
        start = time.perf_counter()
        episodes, env_steps = self.sample_rollout()
        sampled = time.perf_counter()
        # Taken before the learner connector renames and elongates the chunks.
        chunks = [(str(e.id_), int(e.t_started), len(e), bool(e.is_done)) for e in episodes]
        gradients = self.gradient_learner.compute_gradients_from_episodes(episodes)
        report = self._metrics_report_due()
        return {
            "gradients": gradients,
            "worker_index": self.worker_index,
            "weights_version": weights_seq_no(self),
            "env_steps": env_steps,
            "episode_chunks": chunks,
            "sample_s": sampled - start,
            "gradient_s": time.perf_counter() - sampled,
            "env_runner_metrics": self.get_metrics() if report else None,
            "learner_metrics": self.gradient_learner.report_metrics() if report else None,
        }

    def train_on_shared_weights(self, shared: SharedTrainingSpec, seconds: float) -> dict[str, Any]:
        """Hogwild: rollouts, each one's gradients stepping the shared parameters, for at least `seconds`.

        Each rollout starts from the shared parameters as they are then (copied into this worker's
        network) and ends with this worker's step of them; nothing waits on the driver. Returns one
        record per update (worker index, weights version used, version after, env steps, episode
        chunks, sample and gradient seconds) and this worker's EnvRunner and Learner metrics.
        """
        if self._shared_optimizers is None or self._shared_optimizers.shared.spec != shared:
            self._shared_optimizers = WorkerOptimizers(SharedTraining(shared), self.gradient_learner)
        self._attach_tracker_to_learner()
        updates = []
        deadline = time.perf_counter() + seconds
        while True:
            start = time.perf_counter()
            version = self._shared_optimizers.pull()
            set_weights_seq_no(self, version)
            episodes, env_steps = self.sample_rollout()
            sampled = time.perf_counter()
            chunks = tuple(str(e.id_) for e in episodes)
            version_after = self.gradient_learner.update_shared_from_episodes(
                episodes, self._shared_optimizers, self.worker_index, env_steps
            )
            gradient_s = time.perf_counter() - sampled
            updates.append((self.worker_index, version, version_after, env_steps, chunks, sampled - start, gradient_s))
            if time.perf_counter() >= deadline:
                break
        return {
            "updates": updates,
            "worker_index": self.worker_index,
            "env_runner_metrics": self.get_metrics(),
            "learner_metrics": self.gradient_learner.report_metrics(),
        }

    def _metrics_report_due(self) -> bool:
        now = time.perf_counter()
        if now - self._last_metrics_report < self.config.metrics_report_interval_s:
            return False
        self._last_metrics_report = now
        return True

    def sample_rollout(self) -> tuple[list[SingleAgentEpisode], int]:
        """`t_max` locksteps of all K envs: the episode chunks (for the learner) and the env steps taken.

        If an env step fails and `restart_failed_sub_environments` is set, RLlib
        recreates the env; the unfinished rollout is dropped and sampling starts
        again on fresh episodes.
        """
        while True:
            if self._observations is None:
                self._reset_all_envs()
            with onednn_off() if self._sample_without_onednn else contextlib.nullcontext():
                rollout = self._try_rollout()
            if rollout is not None:
                return rollout

    def restart_episodes(self) -> None:
        """Drop the episodes under way: the next rollout resets every env and starts each episode afresh."""
        self._observations = None

    @override(SingleAgentEnvRunner)
    def sample(self, **kwargs) -> list[SingleAgentEpisode]:
        """RLlib's sampler (evaluation, or a caller that wants episodes); the next rollout then starts afresh."""
        self.restart_episodes()  # RLlib's sampler moved the envs on under its own episodes.
        return super().sample(**kwargs)

    def _reset_all_envs(self) -> None:
        observations, _ = reset_envs(self, env_runner_seed(self) if self._seed_next_reset else None)
        self._seed_next_reset = False
        self._observations = observations
        self._episodes = [OngoingEpisode() for _ in range(self.num_envs)]
        self._resetting = np.zeros(self.num_envs, dtype=bool)  # True: this env's next step() is its autoreset
        self._state = None if self._initial_state is None else self._batched_initial_state(self.num_envs)

    def _try_rollout(self) -> tuple[list[SingleAgentEpisode], int] | None:
        request_initial_reset(self)  # RLlib's own sampler shares these envs: it must reset before its next use.
        env_step = env_step_function(self)
        t_max, num_envs = self.config.t_max, self.num_envs
        # As RLlib's sampler: lockstep until the K envs took >= t_max * K env steps between them
        # (autoreset steps do not count), so a K=1 rollout is exactly t_max steps. Every env takes a
        # real step at least every second lockstep, so 2 * t_max rows always suffice.
        target_steps, max_rows = t_max * num_envs, 2 * t_max
        self.module.eval()  # Sampling runs in eval mode; the learner's forward_train switches back to train().
        buffer = RolloutBuffer(
            max_rows, self._observations, self.env.single_observation_space, self.env.single_action_space, self._state
        )
        # The open segment of every env; none for an env whose first step here is its autoreset.
        open_segments: list[Segment | None] = [
            None if self._resetting[k] else Segment(k, 0, 0, episode, episode.t)
            for k, episode in enumerate(self._episodes)
        ]
        finished: list[Segment] = []
        env_steps = 0
        rows = 0
        while env_steps < target_steps:
            t, rows = rows, rows + 1
            actions, state_out = self._act(self._observations, self._state)
            results = env_step(self._actions_for_env(actions))
            if results == ENV_STEP_FAILURE:
                self._observations = None
                return None
            observations, rewards, terminateds, truncateds, infos = results
            buffer.record(t, actions, rewards, observations, state_out)
            stepped = ~self._resetting
            done = (terminateds | truncateds) & stepped
            env_steps += int(stepped.sum())
            for k in np.flatnonzero(stepped):
                episode = self._episodes[k]
                episode.t += 1
                episode.episode_return += float(rewards[k])
            for k in np.flatnonzero(done):
                segment = open_segments[k]
                segment.end, segment.terminated = t + 1, bool(terminateds[k])
                segment.truncated = not segment.terminated
                segment.final_info = infos[k]
                finished.append(segment)
                open_segments[k] = None
            for k in np.flatnonzero(self._resetting):
                self._episodes[k] = OngoingEpisode()
                open_segments[k] = Segment(k, t + 1, t + 1, self._episodes[k], 0)
                if state_out is not None:
                    tree.map_structure(lambda s, init, k=k: s.__setitem__(k, init), state_out, self._initial_state)
            self._resetting = done
            self._observations = observations
            self._state = state_out
        return self._finish_rollout(buffer, rows, finished, open_segments, env_steps), env_steps

    def _finish_rollout(
        self,
        buffer: RolloutBuffer,
        rows: int,
        finished: list[Segment],
        open_segments: list[Segment | None],
        env_steps: int,
    ) -> list[SingleAgentEpisode]:
        """Cut the chunks, run the episode-end callbacks and metrics, carry unfinished episodes on."""
        ongoing = [s for s in open_segments if s is not None]
        for segment in ongoing:
            segment.end = rows
        chunks = [buffer.chunk(segment) for segment in finished + ongoing if segment.end > segment.start]
        for segment in finished:
            episode = segment.episode
            # The callbacks get their own copy: the learner connector renames and elongates its chunks.
            self._episode_end_callback(segment.env_index, buffer.chunk(segment), episode)
            log_episode_metrics(self, episode.t, episode.episode_return, time.perf_counter() - episode.start_time)
        for segment in ongoing:
            if segment.end > segment.start:
                segment.episode.earlier_chunks.append(buffer.chunk(segment))
                segment.episode.last_step = buffer.last_step(segment.env_index, segment.end - 1)
        count_sampled(self, env_steps, len(finished))
        make_callback(
            "on_sample_end",
            callbacks_objects=callback_objects(self),
            callbacks_functions=self.config.callbacks_on_sample_end,
            kwargs=dict(env_runner=self, metrics_logger=self.metrics, samples=chunks),
        )
        return chunks

    def _episode_end_callback(self, env_index: int, last_chunk: SingleAgentEpisode, episode: OngoingEpisode) -> None:
        make_callback(
            "on_episode_end",
            callbacks_objects=callback_objects(self),
            callbacks_functions=self.config.callbacks_on_episode_end,
            kwargs=dict(
                episode=last_chunk,
                prev_episode_chunks=episode.earlier_chunks,
                env_runner=self,
                metrics_logger=self.metrics,
                env=self.env.unwrapped,
                rl_module=self.module,
                env_index=env_index,
            ),
        )

    def _act(self, observations: np.ndarray, state: Any) -> tuple[np.ndarray, Any]:
        """One batched exploration forward pass over the K observations: actions (and the next state)."""
        obs = torch.from_numpy(observations)
        if obs.dtype == torch.float64:
            obs = obs.float()
        batch = {Columns.OBS: obs}
        if state is not None:
            batch = {Columns.OBS: obs.unsqueeze(1), Columns.STATE_IN: tree.map_structure(torch.from_numpy, state)}
        with torch.no_grad():
            out = self._explore(batch)
        logits = out[Columns.ACTION_DIST_INPUTS]
        if state is not None:
            logits = logits[:, 0]
        actions = self._action_dist_cls.from_logits(logits).sample().numpy()
        state_out = None if state is None else tree.map_structure(lambda s: s.numpy(), out[Columns.STATE_OUT])
        return actions, state_out

    def _actions_for_env(self, actions: np.ndarray) -> np.ndarray:
        """The actions as the env takes them: unsquashed or clipped to a Box space, as RLlib's module-to-env does."""
        space = self.env.single_action_space
        if not np.issubdtype(actions.dtype, np.floating):
            return actions
        if self.config.normalize_actions:
            return unsquash_action(actions, space)
        return clip_action(actions, space) if self.config.clip_actions else actions

    def _batched_initial_state(self, num_envs: int) -> Any:
        return tree.map_structure(lambda s: np.repeat(s[None], num_envs, axis=0), self._initial_state)

    def _attach_tracker_to_learner(self) -> None:
        # With TP on, the driver pushes the run's episode-length tracker to every
        # EnvRunner (rl_tp.tp.callbacks); the local Learner's TP targets need it too.
        client = env_runner_tracker(self)
        if (
            client is None
            or client is self._tracker_attached
            or not hasattr(self.gradient_learner, "attach_tp_tracker")
        ):
            return
        self.gradient_learner.attach_tp_tracker(client.handle)
        self._tracker_attached = client
