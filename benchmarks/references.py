"""The two yardsticks `throughput.py` measures training against, in the same run.

- `compute_ceiling`: the same network in plain PyTorch on one thread, no env,
  no RLlib: one batched forward pass per lockstep of K envs and one Adam step
  per K x t_max steps, the work an A3C actor-learner must do per env step.
  Times the number of CPU cores, it is the most env steps/s any A3C-style
  trainer of this network could reach on this machine.
- `sb3_a2c`: Stable-Baselines3's A2C (an external, widely used implementation)
  with K envs, `n_steps = t_max` and one torch thread, on the same environment
  and, where SB3 can express it, the same network. It needs the `bench` extra.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import torch
import tree
from ray.rllib.core.columns import Columns

T_MAX = 20
REPEATS_S = 3.0  # Seconds each timed loop runs for (a quick run that only checks the output may pass less).


def _timed_rate(step, items_per_call: int, seconds: float = REPEATS_S) -> float:
    """Items per second of `step()`, after warm-up, over at least `seconds`."""
    for _ in range(3):
        step()
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        step()
        calls += 1
    return calls * items_per_call / (time.perf_counter() - start)


def compute_ceiling(
    module, observation_space: gym.Space, num_envs: int, num_cores: int, seconds: float = REPEATS_S
) -> dict[str, float]:
    """Env steps/s an A3C worker could reach if acting and learning were all it did (plain PyTorch, 1 thread).

    Each of its two timed loops (acting, learning) runs for `seconds`.
    """
    torch.set_num_threads(1)
    stateful = module.is_stateful()

    def batch_of(rows: int, time_steps: int) -> dict:
        obs = torch.as_tensor(np.stack([observation_space.sample() for _ in range(rows * time_steps)])).float()
        batch = {Columns.OBS: obs}
        if stateful:
            batch[Columns.OBS] = obs.reshape((rows, time_steps) + obs.shape[1:])
            batch[Columns.STATE_IN] = tree.map_structure(
                lambda s: s.unsqueeze(0).repeat_interleave(rows, 0), module.get_initial_state()
            )
        return batch

    act_batch = batch_of(num_envs, 1)
    # A recurrent network learns on K sequences of t_max steps; a feed-forward one on K * t_max rows.
    learn_batch = batch_of(num_envs, T_MAX) if stateful else batch_of(num_envs * T_MAX, 1)
    optimizer = torch.optim.Adam(module.parameters(), lr=1e-4)

    def act():
        with torch.no_grad():
            module.forward_train(act_batch)

    def learn():
        out = module.forward_train(learn_batch)
        loss = (
            out[Columns.ACTION_DIST_INPUTS].mean()
            + module.compute_values(learn_batch, embeddings=out[Columns.EMBEDDINGS]).mean()
        )
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    act_rate = _timed_rate(act, num_envs, seconds)
    learn_rate = _timed_rate(learn, num_envs * T_MAX, seconds)
    per_core = 1.0 / (1.0 / act_rate + 1.0 / learn_rate)
    return {
        "inference_samples_per_s": act_rate,
        "learn_samples_per_s": learn_rate,
        "env_steps_per_s": per_core * num_cores,
    }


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
