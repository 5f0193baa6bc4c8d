"""Where each core's time goes while A3C-TP trains on one machine: the cores left idle, and each process's split.

For each row (environment and A3C variant as `throughput.py` builds them, TP on, 2 workers and
the central learner in the driver, on a 2-CPU Ray session) it trains for a few iterations, then
for `--seconds`:

- without a profiler: the share of both cores' time that /proc/stat counts as idle (idle + iowait)
  while the run trains, and the env steps/s it reached;
- with py-spy recording the driver and each worker at 200 Hz (a second run of the same row, since
  the sampler takes CPU itself): each process's busy samples split into what they were doing:
  the env's step, acting (the sampler's forward pass and the rest of its rollout loop), the
  gradient (learner connector, forward and backward), the optimizer step, moving weights (the
  driver's `ray.put` of the new state, a worker loading it) and Ray's own machinery (task
  dispatch, (de)serialisation), besides waits. py-spy records active samples only, so
  `busy_cores` is a process's busy time in cores.

Each row runs in a fresh Python process (its own Ray). Needs `py-spy` (the `bench` extra).

    python benchmarks/a3c_profile.py                       # CartPole, Mini Pommerman, BipedalWalker; K = 1 and 8
    python benchmarks/a3c_profile.py --rows cartpole:A3C --seconds 20
"""

from __future__ import annotations

import collections
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchlib import benchmark_parser, emit, idle_share, idle_ticks, parse_and_begin, versions

ROWS = ["cartpole:A3C", "cartpole:A3C_K8", "pommerman_rule_based:A3C", "bipedal:A3C", "bipedal:A3C_K8"]
SAMPLE_RATE_HZ = 200
CATEGORIES = [  # (name, substrings of a stack's frames); the first that matches names the sample
    ("wait", ["epoll_wait", "time.sleep", "wait (ray", "(threading.py", "get_objects"]),
    ("env", ["gymnasium/envs", "gymnasium/vector", "gymnasium/wrappers", "rl_tp/envs"]),
    ("optimizer_step", ["torch/optim/"]),
    ("gradient", ["gradients_from_episodes"]),  # both paths' (`compute_...` on the central one)
    ("weights", ["set_module_weights", "convert_to_numpy", "put_object", "get_state (", "pull (rl_tp"]),
    ("acting", ["_try_rollout"]),
    ("ray", ["ray/_private", "ray/_raylet", "ray/actor", "serialization"]),
]


def category(stack: str) -> str:
    return next((name for name, keys in CATEGORIES if any(key in stack for key in keys)), "other")


def split_of(raw_profile: Path, seconds: float) -> dict[str, float]:
    """A py-spy raw profile (collapsed stacks) as shares of busy samples per category, and the busy cores."""
    counts: collections.Counter = collections.Counter()
    for line in raw_profile.read_text().splitlines():
        stack, _, count = line.rpartition(" ")
        if count.isdigit():
            counts[category(stack)] += int(count)
    total = sum(counts.values())
    shares = {name: round(count / total, 4) for name, count in counts.most_common()} if total else {}
    return {"busy_cores": round(total / (SAMPLE_RATE_HZ * seconds), 3), **shares}


def run_row(environment: str, algorithm: str, seconds: float, profile: bool) -> dict:
    """One row in this process: the idle share and env steps/s, or (`profile`) each process's split."""
    import ray
    from throughput import build_config

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    algo = build_config(algorithm, environment, tp_on=True, iteration_s=1.0).build_algo()
    try:
        for _ in range(3):
            algo.train()
        pids = {"driver": os.getpid()}
        worker_pids = algo.env_runner_group.foreach_env_runner(lambda runner: os.getpid(), local_env_runner=False)
        pids.update({f"worker_{index}": pid for index, pid in enumerate(worker_pids)})
        folder = Path(tempfile.mkdtemp(prefix="a3c_profile_")) if profile else None
        spies = {}
        if profile:
            spy = shutil.which("py-spy") or str(Path(sys.executable).parent / "py-spy")
            for name, pid in pids.items():
                command = [spy, "record", "--pid", str(pid), "--duration", str(int(seconds)),
                           "--rate", str(SAMPLE_RATE_HZ), "--format", "raw", "--nonblocking",
                           "--output", str(folder / name)]  # fmt: skip
                spies[name] = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        ticks_before = idle_ticks()
        start, first = time.perf_counter(), algo.train()
        last = first
        while time.perf_counter() - start < seconds:
            last = algo.train()
        wall = time.perf_counter() - start
        ticks_after = idle_ticks()
        for spy_process in spies.values():
            spy_process.wait()
        steps = "num_env_steps_sampled_lifetime"
        figures = {"env_steps_per_s": (last["env_runners"][steps] - first["env_runners"][steps]) / wall}
        if profile:
            figures.update({name: split_of(folder / name, seconds) for name in spies})
            shutil.rmtree(folder, ignore_errors=True)
        else:
            figures["idle_share"] = idle_share(ticks_before, ticks_after)
        return figures
    finally:
        algo.stop()
        ray.shutdown()


def main() -> None:
    parser = benchmark_parser(__doc__, "CartPole K=1 for 5 s, both runs")
    parser.add_argument("--rows", nargs="+", default=ROWS, help="environment:variant pairs (throughput.py's names)")
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument(
        "--row", help="run one row in this process and print its figures (what each fresh process does)"
    )
    parser.add_argument("--profile", action="store_true", help="with --row: the py-spy run")
    args = parse_and_begin(parser)
    if args.row:
        environment, algorithm = args.row.split(":")
        print(json.dumps(run_row(environment, algorithm, args.seconds, args.profile)))
        return
    rows, seconds = (["cartpole:A3C"], 5.0) if args.quick else (args.rows, args.seconds)
    for row in rows:
        figures = {}
        for profile in (False, True):
            command = [sys.executable, __file__, "--row", row, "--seconds", str(seconds)]
            out = subprocess.run(
                command + (["--profile"] if profile else []), capture_output=True, text=True, check=True
            )
            measured = json.loads(out.stdout.strip().splitlines()[-1])
            if profile:  # The profiler's own CPU slows the run: its rate is kept apart.
                measured["profiled_env_steps_per_s"] = measured.pop("env_steps_per_s")
            figures.update(measured)
        environment, algorithm = row.split(":")
        config = {"environment": environment, "algorithm": algorithm, "tp": True, "seconds": seconds}
        emit("a3c_profile", config, figures, versions(["ray", "torch", "py-spy"]))


if __name__ == "__main__":
    main()
