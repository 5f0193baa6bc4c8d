"""A3C throughput on CartPole: env steps/s and learner updates/s with 1 and 2 workers.

Prints one JSON line: for each worker count, the figures of the last training
iteration as A3C reports them (`a3c/env_steps_per_s`, `a3c/updates_per_s`)
plus the mean per-rollout sampling and gradient times on the workers.
`--quick` runs one short iteration per setting (for CI, which checks the JSON).
"""

from __future__ import annotations

import argparse
import json
import os
import platform

import ray

from rl_tp.algorithms import A3CConfig


def measure(num_workers: int, seconds: float, iterations: int) -> dict:
    """Train A3C on CartPole with `num_workers` workers; figures of the last iteration."""
    config = (
        A3CConfig()
        .environment("CartPole-v1")
        .env_runners(num_env_runners=num_workers)
        .reporting(min_time_s_per_iteration=seconds)
        .debugging(seed=0)
    )
    algo = config.build_algo()
    try:
        for _ in range(iterations):
            result = algo.train()
    finally:
        algo.stop()
    a3c = result["a3c"]
    return {
        "env_steps_per_s": round(a3c["env_steps_per_s"], 1),
        "updates_per_s": round(a3c["updates_per_s"], 1),
        "worker_sample_s": round(float(a3c["worker_sample_s"]), 4),
        "worker_gradient_s": round(float(a3c["worker_gradient_s"]), 4),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="one 3 s iteration per setting")
    args = parser.parse_args()
    seconds, iterations = (3.0, 1) if args.quick else (10.0, 3)
    ray.init(num_cpus=max(2, os.cpu_count() or 2), include_dashboard=False, log_to_driver=False)
    try:
        figures = {f"{n}_workers": measure(n, seconds, iterations) for n in (1, 2)}
    finally:
        ray.shutdown()
    print(
        json.dumps(
            {
                "benchmark": "a3c_throughput",
                "config": {"env": "CartPole-v1", "t_max": 20, "fcnet_hiddens": [256, 256], "seconds_per_iteration": seconds, "iterations": iterations},
                "figures": figures,
                "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count()},
                "versions": {"python": platform.python_version(), "ray": ray.__version__},
            }
        )
    )


if __name__ == "__main__":
    main()
