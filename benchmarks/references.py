"""The yardsticks training is measured against: two that `throughput.py` measures in the same run, and one for A3C.

- `compute_ceiling`: the same network in plain PyTorch on one thread, no env,
  no RLlib: one batched forward pass per lockstep of K envs and one Adam step
  per K x t_max steps, the work an A3C actor-learner must do per env step.
  Each of the two loops runs on oneDNN's kernels and on PyTorch's own and
  keeps the faster (A3C's sampler acts without oneDNN where that is faster,
  so a ceiling on the default kernels alone would not be one). Times the
  number of CPU cores, it is the most env steps/s any A3C-style trainer of
  this network could reach on this machine if stepping the env cost nothing.
  Given the env, it also times the plain loop: that work and the env's steps
  interleaved as a worker must do them, still without RLlib (and the env
  alone: `env_step_rate`, K copies in gymnasium's `SyncVectorEnv`, random
  actions), the most a trainer that steps this env could reach.
- `sb3_a2c`: Stable-Baselines3's A2C (an external, widely used implementation)
  with K envs, `n_steps = t_max` and one torch thread, on the same environment
  and, where SB3 can express it, the same network. It needs the `bench` extra.
- `hogwild_a3c_tp`: the A3C-TP authors' own algorithm in plain PyTorch, as their
  code runs it (issue 51's yardstick for A3C on one machine): worker processes
  with one env each, acting one step at a time, each stepping one shared Adam
  (AMSGrad) on shared weights without locks. Its env steps/s is what the
  authors' way of running A3C-TP reaches on this machine with the same network.
"""

from __future__ import annotations

import collections
import contextlib
import copy
import itertools
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import torch.multiprocessing as mp
import tree
from ray.rllib.core.columns import Columns

from rl_tp.tp.columns import TP_PREDICTIONS
from rl_tp.tp.loss import tp_loss
from rl_tp.tp.targets import tp_targets

T_MAX = 20
REPEATS_S = 3.0  # Seconds each timed loop runs for (a quick run that only checks the output may pass less).


def _rate_of(step: Callable[[], int], seconds: float) -> float:
    """Items per second of `step()`, which returns the items it did, after 3 warm-up calls, over at least `seconds`."""
    for _ in range(3):
        step()
    items, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        items += step()
    return items / (time.perf_counter() - start)


def _timed_rate(step: Callable[[], None], items_per_call: int, seconds: float = REPEATS_S) -> float:
    """Items per second of `step()`, which does `items_per_call` items each call (`_rate_of`)."""

    def counted() -> int:
        step()
        return items_per_call

    return _rate_of(counted, seconds)


KERNELS = ("onednn", "pytorch_kernels")
"""The two sets of CPU kernels the ceiling's loops run on: oneDNN's (PyTorch's default) and PyTorch's own."""


@contextlib.contextmanager
def cpu_kernels(kernels: str) -> Iterator[None]:
    """Torch's CPU ops run on `kernels` (one of `KERNELS`) inside the block; the setting is restored after it."""
    if kernels not in KERNELS:
        raise ValueError(f"kernels {kernels!r}: one of {', '.join(KERNELS)}")
    enabled = torch.backends.mkldnn.enabled
    torch.backends.mkldnn.enabled = kernels == "onednn"
    try:
        yield
    finally:
        torch.backends.mkldnn.enabled = enabled


class PlainA3CWork:
    """The network's share of an A3C worker's work, in plain PyTorch: no RLlib, no env.

    `act` is one batched forward pass over K observations (one lockstep of K envs), `learn` one
    forward and backward pass and Adam step over a rollout of K x t_max steps: for a recurrent
    network K sequences of t_max steps, for a feed-forward one K * t_max rows.
    """

    def __init__(self, module, observation_space: gym.Space, num_envs: int) -> None:
        self.module = module
        self._stateful = module.is_stateful()
        self._act_batch = self._batch_of(observation_space, num_envs, 1)
        self._learn_batch = (
            self._batch_of(observation_space, num_envs, T_MAX)
            if self._stateful
            else self._batch_of(observation_space, num_envs * T_MAX, 1)
        )
        self._optimizer = torch.optim.Adam(module.parameters(), lr=1e-4)

    def _batch_of(self, observation_space: gym.Space, rows: int, time_steps: int) -> dict:
        obs = torch.as_tensor(np.stack([observation_space.sample() for _ in range(rows * time_steps)])).float()
        batch = {Columns.OBS: obs}
        if self._stateful:
            batch[Columns.OBS] = obs.reshape((rows, time_steps) + obs.shape[1:])
            batch[Columns.STATE_IN] = tree.map_structure(
                lambda s: s.unsqueeze(0).repeat_interleave(rows, 0), self.module.get_initial_state()
            )
        return batch

    def act(self) -> None:
        with torch.no_grad():
            self.module.forward_train(self._act_batch)

    def learn(self) -> None:
        out = self.module.forward_train(self._learn_batch)
        loss = (
            out[Columns.ACTION_DIST_INPUTS].mean()
            + self.module.compute_values(self._learn_batch, embeddings=out[Columns.EMBEDDINGS]).mean()
        )
        self._optimizer.zero_grad()
        loss.backward()
        self._optimizer.step()


def fastest_kernels(figures: dict[str, float], loop: str) -> str:
    """Of `KERNELS`, those on which `loop` ("inference" or "learn") ran fastest in `compute_ceiling`'s figures."""
    return max(KERNELS, key=lambda kernels: figures[f"{loop}_samples_per_s_{kernels}"])


def plain_rollout(
    work: PlainA3CWork, envs: gym.vector.VectorEnv, act_kernels: str, learn_kernels: str
) -> Callable[[], int]:
    """A call per rollout of the plain loop: `t_max` locksteps (a forward pass, a step of `envs`), then learning.

    The same work as an A3C worker's, in the same order, without RLlib; each call returns the
    env steps it took. Acting on the env's own observations would change nothing it times, so
    the forward pass reads fixed ones and the env takes random actions.
    """
    locksteps = random_locksteps(envs)

    def rollout() -> int:
        steps = 0
        with cpu_kernels(act_kernels):
            for _ in range(T_MAX):
                work.act()
                steps += next(locksteps)
        with cpu_kernels(learn_kernels):
            work.learn()
        return steps

    return rollout


def compute_ceiling(
    module,
    observation_space: gym.Space,
    num_envs: int,
    num_cores: int,
    seconds: float = REPEATS_S,
    make_env: Callable[[], gym.Env] | None = None,
) -> dict[str, float]:
    """Env steps/s an A3C worker could reach if acting and learning were all it did (plain PyTorch, 1 thread).

    Each of its two loops (acting, learning) runs for `seconds` on each of `KERNELS`; the figures
    of all four come back, the ceiling takes each loop's faster. With `make_env` two more figures
    come back, each times `num_cores`: the env's own rate (`env_step_rate`) and the plain loop
    (`plain_rollout`), which shows what interleaving the env with the network costs: the two
    evict each other's data from the caches (RESULTS.md, session 27).
    """
    torch.set_num_threads(1)
    work = PlainA3CWork(module, observation_space, num_envs)
    figures = {}
    for kernels in KERNELS:
        with cpu_kernels(kernels):
            figures[f"inference_samples_per_s_{kernels}"] = _timed_rate(work.act, num_envs, seconds)
            figures[f"learn_samples_per_s_{kernels}"] = _timed_rate(work.learn, num_envs * T_MAX, seconds)
    act_kernels, learn_kernels = fastest_kernels(figures, "inference"), fastest_kernels(figures, "learn")
    act_rate = figures[f"inference_samples_per_s_{act_kernels}"]
    learn_rate = figures[f"learn_samples_per_s_{learn_kernels}"]
    per_core = 1.0 / (1.0 / act_rate + 1.0 / learn_rate)
    figures.update(
        inference_samples_per_s=act_rate, learn_samples_per_s=learn_rate, env_steps_per_s=per_core * num_cores
    )
    if make_env is None:
        return figures
    envs = gym.vector.SyncVectorEnv([make_env] * num_envs)
    rollout = plain_rollout(work, envs, act_kernels, learn_kernels)
    figures["plain_loop_steps_per_s"] = _rate_of(rollout, seconds) * num_cores
    envs.close()
    figures["env_only_steps_per_s"] = env_step_rate(make_env, num_envs, seconds) * num_cores
    return figures


def random_locksteps(envs: gym.vector.VectorEnv) -> Iterator[int]:
    """Steps all of `envs` together with random actions, forever; yields the env steps each lockstep took.

    A step that only resets an env whose episode ended (gymnasium's autoreset) is not an env
    step, as in training.
    """
    envs.reset(seed=0)
    envs.action_space.seed(0)
    actions = [envs.action_space.sample() for _ in range(64)]
    resetting = np.zeros(envs.num_envs, dtype=bool)  # True: this env's next step only resets it
    for lockstep in itertools.count():
        _, _, terminated, truncated, _ = envs.step(actions[lockstep % len(actions)])
        yield int((~resetting).sum())
        resetting = terminated | truncated


def env_step_rate(make_env: Callable[[], gym.Env], num_envs: int, seconds: float = REPEATS_S) -> float:
    """Env steps/s of `num_envs` envs from `make_env` in gymnasium's `SyncVectorEnv`, random actions, one thread.

    Nothing but the env and gymnasium's vector loop: what stepping the env costs a worker.
    """
    envs = gym.vector.SyncVectorEnv([make_env] * num_envs)
    locksteps = random_locksteps(envs)
    rate = _rate_of(lambda: next(locksteps), seconds)
    envs.close()
    return rate


def sb3_a2c(env_id: str, env_config: dict, preset: str, num_envs: int, seconds: float) -> dict[str, float]:
    """Env steps/s of SB3's A2C with `num_envs` envs and one torch thread (RMSprop, n_steps = t_max)."""
    from stable_baselines3 import A2C
    from stable_baselines3.common.env_util import make_vec_env

    import rl_tp  # noqa: F401  (registers the env ids)

    torch.set_num_threads(1)
    env = make_vec_env(env_id, n_envs=num_envs, env_kwargs=env_config, seed=0)
    model = A2C(_sb3_policy(preset), env, n_steps=T_MAX, policy_kwargs=_sb3_policy_kwargs(preset), device="cpu", seed=0)
    model.learn(total_timesteps=num_envs * T_MAX * 10)  # Warm-up.
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        chunk = num_envs * T_MAX * 50
        model.learn(total_timesteps=chunk, reset_num_timesteps=False)
        steps += chunk
    return {"env_steps_per_s": steps / (time.perf_counter() - start)}


def _sb3_policy(preset: str) -> str:
    return "MlpPolicy" if preset == "default" else "CnnPolicy"


def _sb3_policy_kwargs(preset: str) -> dict:
    if preset == "default":
        return {"net_arch": [256, 256]}  # RLlib's default fcnet_hiddens.
    if preset == "paper_pommerman":
        return {"features_extractor_class": _paper_pommerman_extractor(), "net_arch": [], "normalize_images": False}
    raise ValueError(f"no SB3 counterpart for network preset {preset!r} (SB3's A2C has no recurrent policy)")


def _paper_pommerman_extractor():
    """The paper's Pommerman trunk (4 x Conv(32, 3x3, pad 1) + ReLU, FC(128)) as an SB3 feature extractor."""
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    from rl_tp.models.pommerman import POMMERMAN_CONV_CHANNELS, POMMERMAN_DENSE_DIM

    class PaperPommermanExtractor(BaseFeaturesExtractor):
        def __init__(self, observation_space: gym.Space) -> None:
            super().__init__(observation_space, POMMERMAN_DENSE_DIM)
            channels, height, width = observation_space.shape
            layers = []
            for out_channels in POMMERMAN_CONV_CHANNELS:
                layers += [torch.nn.Conv2d(channels, out_channels, 3, padding=1), torch.nn.ReLU()]
                channels = out_channels
            layers += [
                torch.nn.Flatten(),
                torch.nn.Linear(channels * height * width, POMMERMAN_DENSE_DIM),
                torch.nn.ReLU(),
            ]
            self.net = torch.nn.Sequential(*layers)

        def forward(self, observations: torch.Tensor) -> torch.Tensor:
            return self.net(observations)

    return PaperPommermanExtractor


GAMMA = 0.99
ENTROPY_COEFF = 0.01
VF_LOSS_COEFF = 0.5
EPISODE_LENGTH_WINDOW = 100
"""Completed episodes of a worker whose mean length is its N (the paper's running mean)."""
WARMUP_ROLLOUTS = 3
"""Rollouts every Hogwild worker finishes before the timing starts (forks settled, first steps taken)."""
WARMUP_TIMEOUT_S = 120.0
JOIN_TIMEOUT_S = 10.0
"""How long a stopped worker may take to finish its rollout before it is terminated (and the run fails)."""


def shared_amsgrad_adam(module: torch.nn.Module, lr: float) -> torch.optim.Adam:
    """Adam with AMSGrad over `module`'s parameters whose state lives in shared memory: the authors' SharedAdam.

    torch's Adam would create its state on its first step, in the memory of the process that
    steps. Created here up front (the same zeros Adam would create) and `share_memory_()`'d, it
    is inherited by every forked worker, whose `step()` updates it in place: all workers step
    the same statistics, without locks, and the parent can read them after the run.
    """
    optimizer = torch.optim.Adam(module.parameters(), lr=lr, amsgrad=True, foreach=True)
    for param in module.parameters():
        moments = ("exp_avg", "exp_avg_sq", "max_exp_avg_sq")
        optimizer.state[param] = {
            "step": torch.zeros((), dtype=torch.float32).share_memory_(),
            **{name: torch.zeros_like(param).share_memory_() for name in moments},
        }
    return optimizer


class _Episode:
    """Where one worker's env stands: its observation, the LSTM state, the steps since reset, and N.

    The state is carried from one rollout to the next and zeroed when an episode ends; N is the
    mean length of this worker's last `EPISODE_LENGTH_WINDOW` completed episodes (the authors'
    workers keep one N each).
    """

    def __init__(self, env: gym.Env, module: torch.nn.Module, seed: int) -> None:
        self.env = env
        self._initial_state = (
            tree.map_structure(lambda s: s.unsqueeze(0), module.get_initial_state()) if module.is_stateful() else None
        )
        self._lengths: collections.deque[int] = collections.deque(maxlen=EPISODE_LENGTH_WINDOW)
        self.obs, _ = env.reset(seed=seed)
        self.state = self._initial_state
        self.index = 0

    def advance(self, obs: np.ndarray, state: Any) -> None:
        self.obs, self.state, self.index = obs, state, self.index + 1

    def end(self) -> None:
        self._lengths.append(self.index)
        self.obs, _ = self.env.reset()
        self.state, self.index = self._initial_state, 0

    def mean_length(self) -> float | None:
        """N, or None before this worker completed an episode."""
        return float(np.mean(self._lengths)) if self._lengths else None


def _step_outputs(module: torch.nn.Module, obs: np.ndarray, state: Any) -> tuple[torch.Tensor, ...]:
    """`forward_train` on one observation (batch 1, and one time step for a recurrent module), graph kept.

    Returns the action distribution's inputs ([1, n]), V(s) and the TP prediction (scalars),
    and the next LSTM state (None for a feed-forward module).
    """
    batch = {Columns.OBS: torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0)}
    if state is not None:
        batch = {Columns.OBS: batch[Columns.OBS].unsqueeze(1), Columns.STATE_IN: state}
    out = module.forward_train(batch)
    value = module.compute_values(batch, embeddings=out[Columns.EMBEDDINGS])
    return (
        out[Columns.ACTION_DIST_INPUTS].reshape(1, -1),
        value.reshape(()),
        out[TP_PREDICTIONS].reshape(()),
        out.get(Columns.STATE_OUT),
    )


def _for_env(action: torch.Tensor, space: gym.Space) -> np.ndarray | int:
    """The sampled action as the env takes it: clipped to a Box's bounds (the loss keeps the unclipped sample)."""
    if isinstance(space, gym.spaces.Box):
        return np.clip(action.reshape(space.shape).numpy(), space.low, space.high)
    return int(action.item())


@dataclass
class _Rollout:
    """A rollout's steps, each term still attached to its step's forward pass, and V(s_T) to bootstrap on."""

    logps: list[torch.Tensor] = field(default_factory=list)
    entropies: list[torch.Tensor] = field(default_factory=list)
    values: list[torch.Tensor] = field(default_factory=list)
    predictions: list[torch.Tensor] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    step_indices: list[int] = field(default_factory=list)
    bootstrap: float = 0.0


def _rollout(module: torch.nn.Module, episode: _Episode) -> _Rollout:
    """Up to T_MAX steps (fewer where the episode ends), one forward pass each, as the authors' workers act.

    The LSTM state enters detached (truncated backpropagation at the rollout's start). The
    return bootstraps on V(s_T): 0 after a terminal step, V of the last observation otherwise
    (a truncation included), from one more forward pass without a graph.
    """
    if episode.state is not None:
        episode.state = tree.map_structure(torch.Tensor.detach, episode.state)
    dist_cls = module.get_exploration_action_dist_cls()
    rollout, terminated, truncated = _Rollout(), False, False
    while len(rollout.rewards) < T_MAX and not (terminated or truncated):
        logits, value, prediction, state = _step_outputs(module, episode.obs, episode.state)
        dist = dist_cls.from_logits(logits)
        action = dist.sample()
        obs, reward, terminated, truncated, _ = episode.env.step(_for_env(action, episode.env.action_space))
        rollout.logps.append(dist.logp(action).reshape(()))
        rollout.entropies.append(dist.entropy().reshape(()))
        rollout.values.append(value)
        rollout.predictions.append(prediction)
        rollout.rewards.append(float(reward))
        rollout.step_indices.append(episode.index)
        episode.advance(obs, state)
    if not terminated:
        with torch.no_grad():
            rollout.bootstrap = float(_step_outputs(module, episode.obs, episode.state)[1])
    if terminated or truncated:
        episode.end()
    return rollout


def _a3c_tp_loss(rollout: _Rollout, mean_length: float | None, tp_coeff: float) -> torch.Tensor:
    """The authors' loss on one rollout: sums over its steps for A3C, a mean for TP (docs/a3c.md).

    `sum_t(-logp_t A_t - 0.01 H_t) + 0.5 sum_t 0.5 A_t^2 + tp_coeff mean_t (p_t - i_t / N)^2`, with
    A_t = R_t - V(s_t) (held constant in the policy term), R_t the n-step return and i_t / N not
    clipped (the authors' targets). The targets and the TP term are rl-tp's own (`tp_targets`,
    `tp_loss`): before the worker's first episode ends N is unknown, every step is masked out and
    the TP term is an exact zero that still reaches the head, so every parameter, the head's
    included, takes a step of the shared Adam at every update, as in rl-tp.
    """
    returns, ret = [], rollout.bootstrap
    for reward in reversed(rollout.rewards):
        ret = reward + GAMMA * ret
        returns.append(ret)
    advantages = torch.tensor(returns[::-1]) - torch.stack(rollout.values)
    policy = -(torch.stack(rollout.logps) * advantages.detach()).sum()
    entropy = torch.stack(rollout.entropies).sum()
    targets, mask = tp_targets(np.array(rollout.step_indices), mean_length, clip=False)
    terminal_prediction = tp_loss(torch.stack(rollout.predictions), torch.from_numpy(targets), torch.from_numpy(mask))
    return (
        policy
        - ENTROPY_COEFF * entropy
        + VF_LOSS_COEFF * (0.5 * advantages.square()).sum()
        + tp_coeff * terminal_prediction
    )


@dataclass
class _Counters:
    """Env steps and updates of each worker, one shared slot each: every slot has one writer, so no lock."""

    steps: Any
    updates: Any

    def totals(self) -> tuple[int, int]:
        return sum(self.steps), sum(self.updates)


def _hogwild_worker(
    rank: int,
    shared: torch.nn.Module,
    optimizer: torch.optim.Adam,
    make_env: Callable[[], gym.Env],
    tp_coeff: float,
    counters: _Counters,
    stop: Any,
    kernels: str,
) -> None:
    """One actor-learner: load the shared weights, take a rollout, step the shared Adam with its gradient; repeat.

    The gradient is that of a local copy of the network (the authors' workers act and learn on
    their own copy, refreshed from the shared weights at every rollout); the shared parameters'
    `.grad` (private to this process) are pointed at it, and the step updates the shared weights
    and statistics in place, whatever the other workers are doing.
    """
    torch.set_num_threads(1)
    torch.manual_seed(rank)  # The forked workers would otherwise draw the same actions.
    local = copy.deepcopy(shared)  # A private copy: deepcopy does not keep shared memory.
    episode = _Episode(make_env(), local, seed=rank)
    with cpu_kernels(kernels):
        while not stop.is_set():
            local.load_state_dict(shared.state_dict())
            rollout = _rollout(local, episode)
            local.zero_grad()
            # N as it stands after the rollout, as rl-tp's learner connector reads it.
            _a3c_tp_loss(rollout, episode.mean_length(), tp_coeff).backward()
            for shared_param, local_param in zip(shared.parameters(), local.parameters(), strict=True):
                shared_param.grad = local_param.grad
            optimizer.step()
            counters.steps[rank] += len(rollout.rewards)
            counters.updates[rank] += 1


def _raise_if_dead(workers: list) -> None:
    for rank, worker in enumerate(workers):
        if worker.exitcode is not None:
            raise RuntimeError(f"Hogwild worker {rank} died with exit code {worker.exitcode}")


def _wait_until(done: Callable[[], bool], workers: list, timeout_s: float) -> None:
    """Poll `done()` until it holds; raise if a worker dies first or `timeout_s` passes."""
    deadline = time.perf_counter() + timeout_s
    while not done():
        _raise_if_dead(workers)
        if time.perf_counter() > deadline:
            raise TimeoutError(f"Hogwild workers: not done after {timeout_s:g} s")
        time.sleep(0.01)


def _stop(workers: list, stop: Any) -> None:
    """Ask the workers to stop after their rollout; terminate any that has not within `JOIN_TIMEOUT_S`."""
    stop.set()
    for worker in workers:
        worker.join(JOIN_TIMEOUT_S)
        if worker.is_alive():
            worker.terminate()
            worker.join()


def hogwild_a3c_tp(
    make_module: Callable[[], torch.nn.Module],
    make_env: Callable[[], gym.Env],
    num_workers: int = 2,
    seconds: float = REPEATS_S,
    tp_coeff: float = 0.5,
    lr: float = 1e-4,
    kernels: str = "onednn",
) -> dict[str, float]:
    """Env steps/s and updates/s of a plain-PyTorch Hogwild A3C-TP: the authors' algorithm, run their way.

    `make_module()` builds the network (an RLlib module with a TP head, as rl-tp trains it), whose
    weights go into shared memory with a shared AMSGrad Adam (`shared_amsgrad_adam`). Then
    `num_workers` forked processes, one torch thread and one env from `make_env()` each, run
    `_hogwild_worker` until stopped. After every worker finished `WARMUP_ROLLOUTS` rollouts the
    counters are read, and again `seconds` later; the rates are the differences (summed over the
    workers) over the time between. Also returned: `updates` (all the run's, warm-up included)
    and `shared_adam_step`, the fewest steps any parameter's shared Adam statistics took, which
    equals `updates` but for increments lost to the lock-free workers' races.

    `kernels` (one of `KERNELS`) are the CPU kernels the workers run on. The default, oneDNN's, is
    PyTorch's, so the authors' code would run on it; a step's backward pass runs on the kernels its
    forward pass ran on, so one setting covers both. On `paper_bipedal` with 2 workers on this
    project's otherwise idle 2-core machine PyTorch's own reached 680-690 env steps/s and oneDNN's
    390-440 (10 s each, 2026-12-25).

    A worker that dies, or one that does not stop when asked, fails the run with its exit code.
    """
    module = make_module()
    module.share_memory()
    optimizer = shared_amsgrad_adam(module, lr)
    context = mp.get_context("fork")  # The workers inherit the shared tensors, the optimizer and `make_env`.
    counters = _Counters(context.Array("q", num_workers, lock=False), context.Array("q", num_workers, lock=False))
    stop = context.Event()
    workers = [
        context.Process(
            target=_hogwild_worker,
            args=(rank, module, optimizer, make_env, tp_coeff, counters, stop, kernels),
            daemon=True,
        )
        for rank in range(num_workers)
    ]
    for worker in workers:
        worker.start()
    try:
        _wait_until(lambda: min(counters.updates) >= WARMUP_ROLLOUTS, workers, WARMUP_TIMEOUT_S)
        (steps, updates), start = counters.totals(), time.perf_counter()
        _wait_until(lambda: time.perf_counter() - start >= seconds, workers, seconds + 1.0)
        (end_steps, end_updates), wall = counters.totals(), time.perf_counter() - start
    finally:
        _stop(workers, stop)
    for rank, worker in enumerate(workers):
        if worker.exitcode != 0:
            raise RuntimeError(f"Hogwild worker {rank} ended with exit code {worker.exitcode}")
    return {
        "env_steps_per_s": (end_steps - steps) / wall,
        "updates_per_s": (end_updates - updates) / wall,
        "updates": float(counters.totals()[1]),
        "shared_adam_step": min(float(state["step"]) for state in optimizer.state.values()),
    }
