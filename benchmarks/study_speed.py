"""How fast one trial of a study trains, as the study sets it up, and beside variants of its settings.

A study's cost is its trials times the time per trial, and a setting that
leaves the algorithm alone (where the sampling runs, how many envs share a
process) can change the second factor. This script builds one trial of a
study file exactly as `rl_tp.tune` builds it (the study's own settings, the
same `--set` overrides, the same `build_algorithm_config`), each measurement
in a fresh Python process with its own Ray, runs one warm-up iteration, then
measures env steps per second of wall time over the next iterations. Each
`--compare` is another variant of the same trial (a set of `--set`
assignments); the variants are measured in turn (as written, variant, as
written, ...), each figure the median of its repeats, and every variant is
reported as a ratio to the study as written. One trial is measured alone, so
the minutes per trial it projects are for a trial with the machine to itself;
trials that run side by side share the cores.

Where the time goes: with `--profile DIR`, each variant's first run goes on
after its timed iterations for as many again under Python's cProfile (the
profiler slows what it watches, so these iterations are not in the figures),
writes the statistics to `DIR/<variant>.prof` and prints the functions with
the most cumulative time. It profiles the trial's driver process: with
`resources.env_runners=0` that is the sampling and the learner both.

RLlib's own timers are not reported: they are moving averages (coefficient
0.01) that hold on to the first training steps' values for about a hundred
steps, longer than a measurement (PPO's weight-sync timer read 4.5 s in
iterations of 5.5 s).

    python benchmarks/study_speed.py --study tune_configs/minatar_games_ppo_check.yaml --trial 1 \\
        --compare resources.env_runners=0        # PPO's sampling in the trial's own process, or not
    python benchmarks/study_speed.py --study tune_configs/minatar_games_ppo_check.yaml --trial 1 \\
        --set resources.env_runners=0 --repeats 1 --profile /tmp/ppo_profile   # where a PPO iteration goes
    python benchmarks/study_speed.py --quick     # quickstart.yaml's first trial vs 2 envs, one short repeat
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import re
import resource
import sys
import time
from pathlib import Path

import ray
from benchlib import add_label_argument, begin_run, emit, figures_in_fresh_process, interleaved_medians, versions

from rl_tp.study.build import build_algorithm_config
from rl_tp.study.errors import StudyError
from rl_tp.study.load import load_study_file
from rl_tp.study.trials import expand_trials

AS_WRITTEN = "as written"
PROFILE_LINES = 30
QUICK = {
    "study": str(Path(__file__).resolve().parents[1] / "tune_configs" / "quickstart.yaml"),
    "compare": [["resources.envs_per_env_runner=2"]],
    "set": ["rllib.reporting.min_time_s_per_iteration=1"],
}


def trial_settings(study_file: str, overrides: list[str], trial: int) -> tuple[dict, float | None]:
    """Trial `trial` of the study (numbered from 1 as `rl_tp.tune --dry-run` lists them), and its env-step stop.

    A bad file, key or value ends the run with the study's own one-line error.
    """
    try:
        study = load_study_file(study_file, overrides)
        trials = expand_trials(study)
    except StudyError as error:
        sys.exit(f"study_speed.py: {error}")
    if not 1 <= trial <= len(trials):
        sys.exit(f"study_speed.py: --trial {trial}: {study_file} has trials 1 to {len(trials)} (see --dry-run)")
    return trials[trial - 1][1], study.stop.env_steps


def env_steps(result: dict) -> float:
    return float(result["env_runners"]["num_env_steps_sampled_lifetime"])


def measure(settings: dict, iterations: int, profile_path: str | None = None) -> dict[str, float]:
    """Body of a child process: build the trial, one warm-up iteration, then env steps/s over `iterations`.

    With `profile_path`, as many iterations more run under cProfile, and its statistics are saved there.
    """
    ray.init(address="local", include_dashboard=False, log_to_driver=False)
    algo = build_algorithm_config(settings).build_algo()
    try:
        result = algo.train()  # Warm-up: actors started, first weights synced, first episodes begun.
        start_steps, start = env_steps(result), time.perf_counter()
        for _ in range(iterations):
            result = algo.train()
        wall = time.perf_counter() - start
        steps = env_steps(result) - start_steps
        figures = {
            "env_steps_per_s": steps / wall,
            "seconds_per_iteration": wall / iterations,
            "driver_peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        }
        if profile_path:  # As many iterations again, under the profiler and outside the figures.
            profiler = cProfile.Profile()
            profiler.runcall(lambda: [algo.train() for _ in range(iterations)])
            profiler.dump_stats(profile_path)
        return figures
    finally:
        algo.stop()
        ray.shutdown()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", default="tune_configs/quickstart.yaml", help="the study file (a tune_configs/ YAML)")
    parser.add_argument("--trial", type=int, default=1, help="which trial, numbered as `rl_tp.tune --dry-run` lists")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="applied to every variant")
    parser.add_argument(
        "--compare",
        nargs="+",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="one variant: these assignments on top of the study (repeat --compare for more variants)",
    )
    parser.add_argument("--repeats", type=int, default=3, help="runs per variant, alternating (median)")
    parser.add_argument("--iterations", type=int, default=3, help="timed iterations per run, after one warm-up")
    parser.add_argument(
        "--profile", type=Path, metavar="DIR", help="cProfile more iterations of each variant, into DIR/<variant>.prof"
    )
    parser.add_argument("--quick", action="store_true", help="quickstart.yaml's first trial vs 2 envs, one repeat")
    add_label_argument(parser)
    parser.add_argument("--measurement", help=argparse.SUPPRESS)  # Internal: one measurement, in a child process.
    args = parser.parse_args()
    if args.measurement:
        task = json.loads(args.measurement)
        print(json.dumps(measure(task["settings"], task["iterations"], task.get("profile_path"))), flush=True)
        os._exit(0)  # The figures are out; skip the interpreter's teardown, as throughput.py does.
    if args.quick:
        args.study, args.compare, args.set = QUICK["study"], QUICK["compare"], args.set + QUICK["set"]
        args.trial, args.repeats, args.iterations = 1, 1, 1
    begin_run(args.label)
    variants = {AS_WRITTEN: args.set, **{" ".join(assignments): args.set + assignments for assignments in args.compare}}
    trials = {name: trial_settings(args.study, overrides, args.trial) for name, overrides in variants.items()}
    profiles: dict[str, Path] = {}

    def run(name: str) -> dict[str, float]:
        task = {"settings": trials[name][0], "iterations": args.iterations}
        if args.profile and name not in profiles:  # Each variant's first run.
            profiles[name] = args.profile / (re.sub(r"[^\w.=-]+", "_", name) + ".prof")
            task["profile_path"] = str(profiles[name])
        return figures_in_fresh_process(__file__, task, timeout_s=1800)

    if args.profile:
        args.profile.mkdir(parents=True, exist_ok=True)
    medians = interleaved_medians(list(variants), run, args.repeats)
    package_versions = versions(["ray", "torch", "gymnasium"])
    reference = medians[AS_WRITTEN]["env_steps_per_s"]
    print_rows = []
    for name, figures in medians.items():
        figures = {**figures, "ratio_to_as_written": figures["env_steps_per_s"] / reference}
        trial, stop_steps = trials[name]
        if stop_steps is not None:  # One trial of this variant at this rate, as the only trial running.
            figures["minutes_per_trial_alone"] = stop_steps / figures["env_steps_per_s"] / 60.0
        config = {
            "study": args.study,
            "trial": args.trial,
            "variant": name,
            "set": variants[name],
            "algorithm": trial["algorithm"],
            "env": trial["env"],
            "repeats": args.repeats,
            "iterations": args.iterations,
        }
        emit("study_speed", config, figures, package_versions)
        print_rows.append((name, figures))
    print()
    print(f"{'variant':<40} {'env steps/s':>11} {'s/iter':>7} {'ratio':>6}")
    for name, f in print_rows:
        rate, iteration, ratio = f["env_steps_per_s"], f["seconds_per_iteration"], f["ratio_to_as_written"]
        print(f"{name:<40} {rate:>11,.0f} {iteration:>7.2f} {ratio:>6.2f}")
    for name, path in profiles.items():
        print(f"\nprofile of {name} ({path}), the driver process over as many iterations again:")
        pstats.Stats(str(path), stream=sys.stdout).sort_stats("cumulative").print_stats(PROFILE_LINES)


if __name__ == "__main__":
    main()
