"""A3C-TP on one machine against its yardsticks, side by side: issue 51's speed targets.

Each row trains A3C-TP (2 workers, TP on, the row's environment and network as `throughput.py`
builds them) on the hogwild path (`update_path="hogwild"`: workers step shared parameters
themselves) and on the central path (the central learner on the driver), and measures the row's
yardstick, alternating run by run, each in a fresh Python process, for `--repeats` rounds. A
ratio is taken round by round (the run over the yardstick measured beside it), then the median:

- `bipedal_k1`: BipedalWalker in the authors' setting, 1 env per worker, against the plain-PyTorch
  Hogwild A3C-TP of the authors' algorithm (`references.hogwild_a3c_tp`: 2 processes, shared
  AMSGrad Adam, batch-1 LSTM steps). Target: at least 1.2x.
- `bipedal_k8`: the study's configuration (K = 8, 2 requests in flight) against the plain loop
  (`references.compute_ceiling`: the same network and env interleaved, no RLlib). Target: 0.8.
- `cartpole_k8`: CartPole, K = 8, against Stable-Baselines3's A2C (8 envs, n_steps 20, one
  thread). Target: 1.0x.
- `pommerman_k1`: Mini Pommerman against the rule-based opponent, K = 1, against the compute
  ceiling. Target: 0.30.

Every training run also reports the share of the machine's CPU time /proc/stat counts idle while it
trained (target: at most 0.10 on every row).

    python benchmarks/single_node_speed.py                        # every row, 2 rounds (about 20 minutes)
    python benchmarks/single_node_speed.py --rows cartpole_k8 --repeats 3
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
from typing import NamedTuple

import gymnasium as gym
import references
import throughput
from benchlib import benchmark_parser, emit, figures_in_fresh_process, interleaved_runs, parse_and_begin, versions


class Row(NamedTuple):
    environment: str  # a `throughput.ENVIRONMENTS` key
    hogwild: str  # the `throughput.VARIANTS` key of the hogwild run
    central: str  # ... and of the central run beside it
    yardstick: str  # "hogwild_reference", "plain_loop", "sb3_a2c" or "compute_ceiling"
    target: float  # the hogwild run's rate over the yardstick's, at least


ROWS = {
    "bipedal_k1": Row("bipedal", "A3C_HOGWILD", "A3C", "hogwild_reference", 1.2),
    "bipedal_k8": Row("bipedal", "A3C_K8_2IF_HOGWILD", "A3C_K8_2IF", "plain_loop", 0.8),
    "cartpole_k8": Row("cartpole", "A3C_K8_2IF_HOGWILD", "A3C_K8", "sb3_a2c", 1.0),
    "pommerman_k1": Row("pommerman_rule_based", "A3C_HOGWILD", "A3C", "compute_ceiling", 0.30),
}
IDLE_TARGET = 0.10


def yardstick_task(row: Row, seconds: float, quick: bool) -> dict:
    """The yardstick's task: the Hogwild reference and SB3 run `seconds`, the ceiling as throughput.py runs it."""
    num_envs = throughput.VARIANTS[row.hogwild].num_envs
    if row.yardstick == "hogwild_reference":
        return {"kind": "hogwild_reference", "environment": row.environment, "seconds": seconds}
    if row.yardstick == "sb3_a2c":
        return {"kind": "sb3", "environment": row.environment, "num_envs": num_envs, "seconds": seconds}
    loop_s = throughput.QUICK_REFERENCE_S if quick else references.REPEATS_S
    return {"kind": "compute_ceiling", "environment": row.environment, "num_envs": num_envs, "seconds": loop_s}


def yardstick_rate(row: Row, figures: dict[str, float]) -> float:
    return figures["plain_loop_steps_per_s" if row.yardstick == "plain_loop" else "env_steps_per_s"]


def run_measurement(task: dict) -> dict[str, float]:
    """Body of a child process: the plain Hogwild reference here, every other kind as `throughput.py` runs it.

    The reference runs on each of `references.KERNELS` and keeps the faster, as the compute
    ceiling does (on `paper_bipedal` PyTorch's own kernels are 1.6x oneDNN's, its default).
    """
    if task["kind"] != "hogwild_reference":
        return throughput.run_measurement(task)
    env_id, env_config, _ = throughput.ENVIRONMENTS[task["environment"]]
    figures = {}
    for kernels in references.KERNELS:
        rates = references.hogwild_a3c_tp(
            make_module=lambda: throughput.network_and_env(task["environment"])[0],
            make_env=lambda: gym.make(env_id, **env_config),
            num_workers=throughput.NUM_ENV_RUNNERS,
            seconds=task["seconds"],
            kernels=kernels,
        )
        figures.update({f"{key}_{kernels}": value for key, value in rates.items()})
    figures["env_steps_per_s"] = max(figures[f"env_steps_per_s_{kernels}"] for kernels in references.KERNELS)
    return figures


def measure_row(
    name: str, repeats: int, iterations: int, iteration_s: float, quick: bool, package_versions: dict
) -> dict:
    row = ROWS[name]
    training = {"kind": "training", "environment": row.environment, "tp_on": True, "iterations": iterations,
                "iteration_s": iteration_s, "env_runners": throughput.NUM_ENV_RUNNERS}  # fmt: skip
    tasks = {
        "yardstick": yardstick_task(row, seconds=iterations * iteration_s, quick=quick),
        "hogwild": {**training, "algorithm": row.hogwild},
        "central": {**training, "algorithm": row.central},
    }
    runs = interleaved_runs(list(tasks), lambda side: figures_in_fresh_process(__file__, tasks[side]), repeats)
    yardsticks = [yardstick_rate(row, figures) for figures in runs["yardstick"]]
    figures: dict[str, float | bool | list] = {}
    for side in ("hogwild", "central"):
        rates = [run["env_steps_per_s"] for run in runs[side]]
        ratios = [rate / yardstick for rate, yardstick in zip(rates, yardsticks, strict=True)]
        figures[f"env_steps_per_s_{side}"] = statistics.median(rates)
        figures[f"ratio_to_{row.yardstick}_{side}"] = statistics.median(ratios)
        figures[f"ratios_{side}"] = ratios
        figures[f"idle_share_{side}"] = statistics.median(run["idle_share"] for run in runs[side])
    figures[f"{row.yardstick}_steps_per_s"] = statistics.median(yardsticks)
    figures["hogwild_over_central"] = statistics.median(
        h["env_steps_per_s"] / c["env_steps_per_s"] for h, c in zip(runs["hogwild"], runs["central"], strict=True)
    )
    figures["target"] = row.target
    figures["target_met"] = figures[f"ratio_to_{row.yardstick}_hogwild"] >= row.target
    figures["idle_target_met"] = figures["idle_share_hogwild"] <= IDLE_TARGET
    config = {"row": name, **row._asdict(), "repeats": repeats, "iterations": iterations, "iteration_s": iteration_s}
    return emit("single_node_speed", config, figures, package_versions)


def main() -> None:
    parser = benchmark_parser(__doc__, "the cartpole_k8 row, one short round")
    parser.add_argument("--rows", nargs="+", choices=list(ROWS), default=list(ROWS))
    parser.add_argument("--repeats", type=int, default=2, help="rounds per row (each side once per round)")
    parser.add_argument("--iterations", type=int, default=2, help="timed iterations per training run")
    parser.add_argument("--iteration-s", type=float, default=10.0, help="min_time_s_per_iteration")
    parser.add_argument("--measurement", help=argparse.SUPPRESS)  # Internal: one measurement, in a child.
    args = parse_and_begin(parser)
    if args.measurement:
        print(json.dumps(run_measurement(json.loads(args.measurement))), flush=True)
        os._exit(0)  # As throughput.py: skip a teardown that may abort after the figures are out.
    rows, repeats, iterations, iteration_s = (
        (["cartpole_k8"], 1, 1, 1.0) if args.quick else (args.rows, args.repeats, args.iterations, args.iteration_s)
    )
    package_versions = versions(["ray", "torch", "gymnasium", "stable_baselines3"])
    records = [measure_row(name, repeats, iterations, iteration_s, args.quick, package_versions) for name in rows]
    print()
    print(f"{'row':<13} {'yardstick':<18} {'hogwild/s':>10} {'central/s':>10} {'ratio':>6} {'target':>6} {'idle':>5}")
    for record in records:
        config, f = record["config"], record["figures"]
        print(
            f"{config['row']:<13} {config['yardstick']:<18} {f['env_steps_per_s_hogwild']:>10,.0f} "
            f"{f['env_steps_per_s_central']:>10,.0f} {f['ratio_to_' + config['yardstick'] + '_hogwild']:>6.2f} "
            f"{config['target']:>6.2f} {f['idle_share_hogwild']:>5.2f}"
        )


if __name__ == "__main__":
    main()
