"""What TP costs an A3C worker, measured in one process: TP off and on alternating update by update.

`throughput.py` measures TP off and on as whole distributed runs, each in a
fresh process; on a 2-core machine two such runs differ by 5-20% for reasons
that have nothing to do with TP (which core the driver lands on, what else
ran), so its on/off ratios cannot tell 0.97 from 1.0. This script removes
that noise: it builds two A3C workers (`A3CEnvRunner`, no Ray actor, no
driver) with the same network and environment, one with TP off
(`tp_coeff=0`, the baseline bit for bit) and one with TP on (0.5), and times
their full per-update work (`sample_and_compute_gradients`: the K-env
rollout, the learner connector with the TP targets, the loss, the gradients,
the TP statistics and the metrics) on one torch thread, alternating between
the two update by update, so that whatever else the machine does falls on
both alike. The updates are grouped into blocks of a few seconds; each block
gives one ratio (TP on env steps/s over TP off, each from that block's own
updates); the figure is the median of the blocks with a bootstrap 95%
interval. N, which the run's tracker actor would supply, is a constant here.

What it leaves out is what TP adds outside a worker: the tracker actor
(a third process, reported to once per rollout) and the driver applying the
TP head's few extra gradients; `throughput.py`'s distributed rows hold those.

    python benchmarks/tp_overhead.py           # CartPole and Mini Pommerman, K=1 and K=8; Pong K=1
    python benchmarks/tp_overhead.py --quick   # CartPole K=1, two short blocks (CI checks its JSON)
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import torch
from benchlib import (
    alternating_blocks,
    benchmark_parser,
    emit,
    parse_and_begin,
    print_ratio_table,
    ratio_figures,
    versions,
)
from throughput import ENVIRONMENTS, build_config

from rl_tp.algorithms.a3c.env_runner import A3CEnvRunner

ASSUMED_MEAN_LENGTH = 100.0  # N for the TP targets (the tracker actor's figure in a real run).
ROWS = [("cartpole", "A3C"), ("cartpole", "A3C_K8"), ("pommerman_rule_based", "A3C"),
        ("pommerman_rule_based", "A3C_K8"), ("pong", "A3C")]  # fmt: skip


def build_worker(environment: str, algorithm: str, tp_on: bool) -> A3CEnvRunner:
    """One A3C worker in this process, configured as `throughput.py` configures its runs."""
    config = build_config(algorithm, environment, tp_on, iteration_s=0).debugging(seed=0)
    worker = A3CEnvRunner(config=config, worker_index=1, num_workers=1)
    if tp_on:
        worker.gradient_learner.fix_mean_episode_length(ASSUMED_MEAN_LENGTH)
    return worker


def measure_row(environment: str, algorithm: str, blocks: int, block_s: float, warmup: int) -> dict[str, float]:
    """Paired TP on/off figures of one environment and worker variant."""
    workers = {tp_on: build_worker(environment, algorithm, tp_on) for tp_on in (False, True)}
    updates = {
        tp_on: lambda worker=worker: worker.sample_and_compute_gradients(weights=None, weights_version=0)["env_steps"]
        for tp_on, worker in workers.items()
    }
    try:
        for update in updates.values():
            for _ in range(warmup):
                update()
        seconds_per_step = alternating_blocks(updates, blocks, block_s, clock=time.perf_counter)
        off, on = (1.0 / np.array(seconds_per_step[tp_on]) for tp_on in (False, True))
        return ratio_figures("tp_overhead_ratio", on, off, {"env_steps_per_s_tp_off": off, "env_steps_per_s_tp_on": on})
    finally:
        for worker in workers.values():
            worker.stop()


def emit_block_rows(
    benchmark: str,
    rows: list[tuple[str, str]],
    measure: Callable[[str, str], dict],
    blocks: int,
    block_s: float,
    extra_config: Callable[[str, str], dict] = lambda environment, algorithm: {},
) -> list[tuple[str, str, dict]]:
    """Emit each row of an in-process block comparison (this script's, `worker_vs_plain.py`'s) with its setting."""
    package_versions = versions(["ray", "torch", "gymnasium"])
    results = []
    for environment, algorithm in rows:
        config = {
            "environment": environment,
            "env_id": ENVIRONMENTS[environment][0],
            "algorithm": algorithm,
            **extra_config(environment, algorithm),
            "blocks": blocks,
            "block_s": block_s,
            "torch_threads": 1,
        }
        figures = measure(environment, algorithm)
        emit(benchmark, config, figures, package_versions)
        results.append((environment, algorithm, figures))
    return results


def main() -> None:
    parser = benchmark_parser(__doc__, "CartPole K=1, two short blocks")
    parser.add_argument("--blocks", type=int, default=12, help="blocks of interleaved TP off/on updates per row")
    parser.add_argument("--block-s", type=float, default=6.0, help="seconds per block (both workers together)")
    args = parse_and_begin(parser)
    rows = ROWS[:1] if args.quick else ROWS
    blocks, block_s, warmup = (2, 0.6, 2) if args.quick else (args.blocks, args.block_s, 10)
    torch.set_num_threads(1)  # One worker per core, as in the distributed runs.
    results = emit_block_rows(
        "tp_overhead_worker",
        rows,
        lambda environment, algorithm: measure_row(environment, algorithm, blocks, block_s, warmup),
        blocks,
        block_s,
    )

    columns = [("TP off/s", "env_steps_per_s_tp_off", 9, ",.0f"), ("TP on/s", "env_steps_per_s_tp_on", 9, ",.0f")]
    print_ratio_table(results, columns, ratio=("on/off", "tp_overhead_ratio", 7, ".3f"))


if __name__ == "__main__":
    main()
