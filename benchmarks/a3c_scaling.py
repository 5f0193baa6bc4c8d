"""A3C's scaling: env steps/s and learner updates/s with 1, 2 and 4 workers on CartPole.

One JSON line per worker count, with the figures A3C reports for its last
training iteration (`a3c/env_steps_per_s`, `a3c/updates_per_s`) and the mean
per-rollout sampling and gradient times on the workers, then a table.
`--quick` runs 1 and 2 workers for one short iteration (CI checks the JSON).
"""

from __future__ import annotations

import ray
from benchlib import benchmark_parser, emit, parse_and_begin, versions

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
        "env_steps_per_s": float(a3c["env_steps_per_s"]),
        "updates_per_s": float(a3c["updates_per_s"]),
        "worker_sample_s": float(a3c["worker_sample_s"]),
        "worker_gradient_s": float(a3c["worker_gradient_s"]),
    }


def main() -> None:
    parser = benchmark_parser(__doc__, "1 and 2 workers, one 3 s iteration each")
    args = parse_and_begin(parser)
    worker_counts, seconds, iterations = ((1, 2), 3.0, 1) if args.quick else ((1, 2, 4), 10.0, 3)
    package_versions = versions(["ray", "torch"])
    # Enough logical CPUs for every worker: on a 2-core machine, 4 workers share the cores.
    ray.init(address="local", num_cpus=max(worker_counts), include_dashboard=False, log_to_driver=False)
    rows = []
    try:
        for workers in worker_counts:
            figures = measure(workers, seconds, iterations)
            config = {
                "env": "CartPole-v1",
                "workers": workers,
                "t_max": 20,
                "seconds_per_iteration": seconds,
                "iterations": iterations,
            }
            rows.append((workers, figures))
            emit("a3c_scaling", config, figures, package_versions)
    finally:
        ray.shutdown()
    print()
    print(f"{'workers':>7} {'env steps/s':>12} {'updates/s':>10} {'sample s':>9} {'grad s':>8}")
    for workers, f in rows:
        print(
            f"{workers:>7} {f['env_steps_per_s']:>12,.0f} {f['updates_per_s']:>10.1f} "
            f"{f['worker_sample_s']:>9.4f} {f['worker_gradient_s']:>8.4f}"
        )


if __name__ == "__main__":
    main()
