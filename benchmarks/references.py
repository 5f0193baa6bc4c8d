"""The two yardsticks `throughput.py` measures training against, in the same run.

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
"""

from __future__ import annotations

import contextlib
import itertools
import time
from collections.abc import Callable, Iterator

import gymnasium as gym
import numpy as np
import torch
import tree
from ray.rllib.core.columns import Columns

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
