"""What an A3C worker costs per env step against the plain loop doing the same work, in one process.

`throughput.py` sets the distributed runs beside the plain loop (`references.plain_rollout`:
the worker's work, a forward pass and an env step per lockstep of K envs, then one learning
step per rollout, in plain PyTorch and gymnasium) measured in another process. That ratio
mixes two costs: what the worker itself adds (RLlib's module call path and learner connector,
the TP targets, the sampler's bookkeeping, the vector env's wrappers) and what the distributed
run adds around it (the driver's central learner, Ray). This script isolates the first: it
builds one A3C worker (`A3CEnvRunner`, TP on at 0.5, no Ray actor, no driver) and the plain
loop on the same network and env, and times their rollouts on one torch thread, alternating
rollout by rollout, so that whatever else the machine does (its speed drifts by up to 2x within
minutes here) falls on both alike. Each block of a few seconds gives one ratio (worker CPU per
env step over the plain loop's); the figure is the median of the blocks with a bootstrap 95%
interval. Both count CPU time of this thread, not wall time.

    python benchmarks/worker_vs_plain.py           # BipedalWalker (the authors' setting) and Mini Pommerman, K=8
    python benchmarks/worker_vs_plain.py --quick   # CartPole K=1, two short blocks (CI checks its JSON)
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import references
import torch
from benchlib import (
    alternating_blocks,
    benchmark_parser,
    parse_and_begin,
    print_ratio_table,
    ratio_figures,
)
from throughput import ENVIRONMENTS, VARIANTS, network_and_env
from tp_overhead import build_worker, emit_block_rows

ROWS = [("bipedal", "A3C_K8"), ("pommerman_rule_based", "A3C_K8")]
KERNEL_PROBE_S = 1.0
"""Seconds of each loop of `references.compute_ceiling` that picks the plain loop's kernels (quick: 0.1)."""


def build_plain_loop(environment: str, algorithm: str, probe_s: float) -> tuple:
    """The plain loop on a fresh copy of the worker's network and env: (one-rollout callable, its vector env)."""
    env_id, env_config, _ = ENVIRONMENTS[environment]
    num_envs = VARIANTS[algorithm][1]
    module, env = network_and_env(environment)
    kernels = references.compute_ceiling(module, env.observation_space, num_envs, 1, probe_s)
    work = references.PlainA3CWork(module, env.observation_space, num_envs)
    envs = gym.vector.SyncVectorEnv([lambda: gym.make(env_id, **env_config)] * num_envs)
    act_kernels = references.fastest_kernels(kernels, "inference")
    learn_kernels = references.fastest_kernels(kernels, "learn")
    return references.plain_rollout(work, envs, act_kernels, learn_kernels), envs


def measure_row(environment: str, algorithm: str, blocks: int, block_s: float, warmup: int, probe_s: float) -> dict:
    """The worker's and the plain loop's CPU per env step, and their ratio with its interval."""
    worker = build_worker(environment, algorithm, tp_on=True)
    plain, envs = build_plain_loop(environment, algorithm, probe_s)
    rollouts = {
        "worker": lambda: worker.sample_and_compute_gradients(weights=None, weights_version=0)["env_steps"],
        "plain": plain,
    }
    try:
        for _ in range(warmup):
            for rollout in rollouts.values():
                rollout()
        seconds_per_step = alternating_blocks(rollouts, blocks, block_s, clock=time.thread_time)
        worker_ms, plain_ms = (1e3 * np.array(seconds_per_step[side]) for side in ("worker", "plain"))
        medians = {"worker_cpu_ms_per_env_step": worker_ms, "plain_loop_cpu_ms_per_env_step": plain_ms}
        return ratio_figures("worker_over_plain_loop", worker_ms, plain_ms, medians)
    finally:
        worker.stop()
        envs.close()


def main() -> None:
    parser = benchmark_parser(__doc__, "CartPole K=1, two short blocks")
    parser.add_argument("--blocks", type=int, default=12, help="blocks of alternating rollouts per row")
    parser.add_argument("--block-s", type=float, default=6.0, help="seconds per block (both sides together)")
    args = parse_and_begin(parser)
    rows = [("cartpole", "A3C")] if args.quick else ROWS
    quick = (2, 0.6, 2, 0.1)
    blocks, block_s, warmup, probe_s = quick if args.quick else (args.blocks, args.block_s, 5, KERNEL_PROBE_S)
    torch.set_num_threads(1)  # One worker per core, as in the distributed runs.
    results = emit_block_rows(
        "worker_vs_plain_loop",
        rows,
        lambda environment, algorithm: measure_row(environment, algorithm, blocks, block_s, warmup, probe_s),
        blocks,
        block_s,
        lambda environment, algorithm: {"envs_per_worker": VARIANTS[algorithm][1]},
    )

    columns = [
        ("worker ms", "worker_cpu_ms_per_env_step", 10, ".3f"),
        ("plain ms", "plain_loop_cpu_ms_per_env_step", 9, ".3f"),
    ]
    print_ratio_table(results, columns, ratio=("ratio", "worker_over_plain_loop", 6, ".2f"))


if __name__ == "__main__":
    main()
