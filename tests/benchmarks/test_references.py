"""The yardsticks of `benchmarks/references.py`: the compute ceiling's kernels and the env's own step rate.

The ceiling keeps each loop's faster kernels, so its figures must agree with each other
exactly; the env's steps must be counted as in training, never gymnasium's autoreset steps.
"""

import itertools
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # as the scripts import each other
import references  # noqa: E402
import throughput  # noqa: E402

EPISODE_STEPS = 3


class ThreeStepEnv(gym.Env):
    """Every episode ends on its third step."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self.t += 1
        return np.zeros(2, np.float32), 0.0, self.t == EPISODE_STEPS, False, {}


def test_random_locksteps_count_env_steps_and_leave_autoresets_out():
    envs = gym.vector.SyncVectorEnv([ThreeStepEnv] * 2)
    # Per env and episode: 3 steps, then one lockstep that only resets it (gymnasium's autoreset).
    counted = list(itertools.islice(references.random_locksteps(envs), 8))
    assert counted == [2, 2, 2, 0, 2, 2, 2, 0]
    assert references.env_step_rate(ThreeStepEnv, num_envs=2, seconds=0.05) > 0


def test_the_kernel_switch_sets_onednn_inside_and_restores_it_after_an_error():
    before = torch.backends.mkldnn.enabled
    with references.cpu_kernels("pytorch_kernels"):
        assert torch.backends.mkldnn.enabled is False
    with references.cpu_kernels("onednn"):
        assert torch.backends.mkldnn.enabled is True
    with pytest.raises(RuntimeError), references.cpu_kernels("pytorch_kernels"):
        raise RuntimeError("inside")
    assert torch.backends.mkldnn.enabled is before
    unknown = "kernels 'mkl': one of onednn, pytorch_kernels"
    with pytest.raises(ValueError, match=unknown), references.cpu_kernels("mkl"):
        pass


def test_the_compute_ceiling_keeps_each_loops_faster_kernels_and_times_the_plain_loop_with_the_env():
    before = torch.backends.mkldnn.enabled
    figures = throughput.measure_compute_ceiling("cartpole", num_envs=2, seconds=0.05)
    assert torch.backends.mkldnn.enabled is before
    for loop in ("inference", "learn"):
        by_kernels = [figures[f"{loop}_samples_per_s_{kernels}"] for kernels in references.KERNELS]
        assert all(rate > 0 for rate in by_kernels)
        assert figures[f"{loop}_samples_per_s"] == max(by_kernels)
    cores = throughput.NUM_ENV_RUNNERS
    per_core = 1 / (1 / figures["inference_samples_per_s"] + 1 / figures["learn_samples_per_s"])
    assert figures["env_steps_per_s"] == pytest.approx(cores * per_core)
    assert figures["plain_loop_steps_per_s"] > 0 and figures["env_only_steps_per_s"] > 0


def test_without_an_env_the_ceiling_is_the_networks_alone():
    module, env = throughput.network_and_env("cartpole")
    figures = references.compute_ceiling(module, env.observation_space, 2, 2, seconds=0.05)
    assert figures["env_steps_per_s"] > 0
    assert "plain_loop_steps_per_s" not in figures and "env_only_steps_per_s" not in figures
