"""Training throughput with TP off and on, beside the machine's compute ceiling and Stable-Baselines3.

For each algorithm variant (A3C with K=1 and K=8 envs per worker, IMPALA,
APPO and PPO with 8 envs per EnvRunner) and environment (CartPole, Pong with
the paper's network, Mini Pommerman against the rule-based opponent,
BipedalWalker in the authors' continuous setting) it
builds the algorithm with 2 EnvRunners and the learner in the driver, warms up
one iteration, then measures env steps per second of wall time over the next
iterations, TP off and on interleaved (off, on, off, on, ...), median of the
repeats. In the same run it measures the two yardsticks of `references.py`:
the plain-PyTorch compute ceiling of the same network (act + learn every
step, one thread per core, K envs per worker, each loop on the faster of
oneDNN's and PyTorch's own kernels) and the plain loop (that work with the
env's steps interleaved, as a worker does it, still without RLlib), measured
in every round beside the training runs so that each fraction of them compares
runs that met the machine in the same state; and SB3's A2C with K envs on
one thread (CartPole and Mini Pommerman; SB3's A2C has no recurrent policy
for Pong's LSTM network). Every measurement runs in a fresh Python process (with its own Ray),
so the learner's peak resident memory is that run's alone and no run inherits
another's warm caches. It reports the TP overhead ratio (on / off), where the
time goes (CPU seconds of the learner process and of the EnvRunners per second
of wall time, and the cores left idle or to Ray's own processes; A3C adds its
per-rollout sampling and gradient times), peak resident memory of the learner
and of one EnvRunner, and each figure as a fraction of the random-action
sampler's rate: the same EnvRunners stepping the same wrapped environment with
random actions and no learning (rows `random_action_sampler`, figures
`fraction_of_random_action_sampler_*`; rows before session 28 call them
`ceiling` and `fraction_of_ceiling_*`, the same measurement).

    python benchmarks/throughput.py            # every variant x environment, 3 repeats
    python benchmarks/throughput.py --quick    # A3C (K=1) on CartPole, one EnvRunner, one repeat (CI checks its JSON)
    python benchmarks/throughput.py --baseline ../base --algorithms A3C   # this code vs ../base's, TP on
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import time
from pathlib import Path
from typing import NamedTuple

import gymnasium as gym
import ray
import references
from benchlib import (
    add_label_argument,
    begin_run,
    benchmark_parser,
    checkout_commit,
    emit,
    figures_in_fresh_process,
    idle_share,
    idle_ticks,
    interleaved_medians,
    interleaved_runs,
    medians_of,
    versions,
)
from ray.rllib.algorithms.appo import APPOConfig
from ray.rllib.algorithms.impala import IMPALAConfig
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core import DEFAULT_MODULE_ID

import rl_tp
from rl_tp.algorithms import A3CConfig
from rl_tp.models import apply_network_preset

NUM_ENV_RUNNERS = 2
QUICK_ENV_RUNNERS = 1
"""EnvRunners of `--quick`'s measurements (CI checks their output; each one more is a process start). A
`--quick --baseline` against a checkout older than this setting runs its side with NUM_ENV_RUNNERS."""


class Variant(NamedTuple):
    config_class: type
    num_envs: int  # per EnvRunner
    requests_in_flight: int  # per EnvRunner
    update_path: str = "central"  # A3C's `update_path`


VARIANTS = {
    "A3C": Variant(A3CConfig, 1, 1),
    "A3C_2IF": Variant(A3CConfig, 1, 2),  # two requests in flight per worker: no idle round trip
    "A3C_K8": Variant(A3CConfig, 8, 1),
    "A3C_K8_2IF": Variant(A3CConfig, 8, 2),
    "A3C_HOGWILD": Variant(A3CConfig, 1, 1, "hogwild"),  # workers step shared parameters themselves
    "A3C_K8_HOGWILD": Variant(A3CConfig, 8, 1, "hogwild"),
    "A3C_K8_2IF_HOGWILD": Variant(A3CConfig, 8, 2, "hogwild"),
    "IMPALA": Variant(IMPALAConfig, 8, 1),
    "APPO": Variant(APPOConfig, 8, 1),
    "PPO": Variant(PPOConfig, 8, 1),
}
SB3_PRESETS = ("default", "paper_pommerman")  # Networks SB3's A2C can express.
QUICK_REFERENCE_S = 0.5
"""Seconds of each yardstick's timed loop in `--quick`, which checks the output, not the figures (else 3; SB3 20)."""
# environment -> (env id, env config, network preset)
ENVIRONMENTS = {
    "cartpole": ("CartPole-v1", {}, "default"),
    "pong": ("rl_tp/PaperAtari-v0", {"game": "Pong"}, "paper_atari"),
    "pommerman_rule_based": ("rl_tp/MiniPommerman-v0", {"opponent": "rule_based"}, "paper_pommerman"),
    "bipedal": ("rl_tp/PaperBipedalWalker-v0", {}, "paper_bipedal"),
}
# The A3C-TP authors' continuous setting (docs/a3c.md): their Gaussian on every algorithm, AMSGrad on A3C,
# their linear TP head regressing unclipped targets.
MODEL_OPTIONS = {"bipedal": {"box_policy": "softplus_variance"}}
A3C_OPTIONS = {"bipedal": {"optimizer": "adam_amsgrad"}}
TP_OPTIONS = {"bipedal": {"head": "linear", "clip": False}}
# RLlib's PPO defaults (4,000-step batches, 30 epochs of 128-step minibatches) make one iteration
# on a conv network take minutes on 2 CPU cores; on the image-like environments PPO uses the
# usual Atari setting instead (1,024-step batches, 4 epochs of 256-step minibatches).
PPO_ON_CONV_NETWORKS = {"train_batch_size_per_learner": 1024, "minibatch_size": 256, "num_epochs": 4}


def build_config(algorithm: str, environment: str, tp_on: bool, iteration_s: float, env_runners: int = NUM_ENV_RUNNERS):
    """The variant's RLlib defaults and envs per runner, the environment's network preset, TP on (0.5) or off (0)."""
    env_id, env_config, preset = ENVIRONMENTS[environment]
    config_class, num_envs, requests_in_flight, update_path = VARIANTS[algorithm]
    config = (
        config_class()
        .environment(env_id, env_config=env_config)
        .env_runners(
            num_env_runners=env_runners,
            num_envs_per_env_runner=num_envs,
            max_requests_in_flight_per_env_runner=requests_in_flight,
        )
        .learners(num_learners=0)
        .reporting(min_time_s_per_iteration=iteration_s)
    )
    if preset != "default":
        # A3C's own default max_seq_len is t_max + 1 (a rollout and its bootstrap step: one sequence).
        sequence = {} if config_class is A3CConfig else {"max_seq_len": 20}
        config = config.rl_module(model_config={**sequence, **MODEL_OPTIONS.get(environment, {})})
        if config_class is PPOConfig:
            config = config.training(**PPO_ON_CONV_NETWORKS)
    if config_class is A3CConfig:
        config = config.training(update_path=update_path, **A3C_OPTIONS.get(environment, {}))
    config = apply_network_preset(config, preset)
    return rl_tp.with_terminal_prediction(config, tp_coeff=0.5 if tp_on else 0.0, **TP_OPTIONS.get(environment, {}))


def peak_rss_mb() -> float:
    """Peak resident memory of the calling process (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def cpu_seconds() -> float:
    """User + system CPU time the calling process has used so far."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def measure_training(
    algorithm: str, environment: str, tp_on: bool, iterations: int, iteration_s: float, env_runners: int
) -> dict[str, float]:
    algo = build_config(algorithm, environment, tp_on, iteration_s, env_runners).build_algo()
    runners = algo.env_runner_group
    try:
        result = algo.train()  # Warm-up: actors started, first weights synced.
        start_steps = result["num_env_steps_sampled_lifetime"]
        runners_cpu_start = sum(runners.foreach_env_runner(lambda _: cpu_seconds(), local_env_runner=False))
        learner_cpu_start, ticks_start, start = cpu_seconds(), idle_ticks(), time.perf_counter()
        for _ in range(iterations):
            result = algo.train()
        wall, ticks = time.perf_counter() - start, idle_ticks()
        learner_cpu = cpu_seconds() - learner_cpu_start
        runner_cpu = (
            sum(runners.foreach_env_runner(lambda _: cpu_seconds(), local_env_runner=False)) - runners_cpu_start
        )
        figures = {
            "env_steps_per_s": (result["num_env_steps_sampled_lifetime"] - start_steps) / wall,
            # Where the time goes, in cores busy per second of wall time.
            "learner_process_cpu_cores": learner_cpu / wall,
            "env_runners_cpu_cores": runner_cpu / wall,
            "idle_or_other_cores": max(os.cpu_count() - (learner_cpu + runner_cpu) / wall, 0.0),
            # The machine's idle share meanwhile, from /proc/stat: what `idle_or_other_cores` is not (it
            # also counts Ray's own processes, RESULTS.md session 28).
            "idle_share": idle_share(ticks_start, ticks),
        }
        if "a3c" in result:  # A3C's own breakdown: per-rollout time on a worker, and updates applied.
            for key in ("updates_per_s", "worker_sample_s", "worker_gradient_s"):
                figures[f"a3c_{key}"] = float(result["a3c"][key])
        figures["learner_peak_rss_mb"] = peak_rss_mb()  # The learner lives in this process.
        figures["env_runner_peak_rss_mb"] = max(
            runners.foreach_env_runner(lambda _: peak_rss_mb(), local_env_runner=False)
        )
        return figures
    finally:
        algo.stop()


RANDOM_ACTION_SAMPLER = "random_action_sampler"
"""The rows of the EnvRunners' random-action rate (called `ceiling` before session 28)."""


def measure_random_action_sampler(environment: str, steps_per_runner: int, env_runners: int) -> dict[str, float]:
    """Env steps/s of the same EnvRunners with random actions: what sampling alone reaches here."""
    algo = build_config("PPO", environment, tp_on=False, iteration_s=0, env_runners=env_runners).build_algo()
    try:
        group = algo.env_runner_group
        group.foreach_env_runner(lambda er: er.sample(num_timesteps=100, random_actions=True), local_env_runner=False)
        start = time.perf_counter()
        group.foreach_env_runner(
            lambda er: er.sample(num_timesteps=steps_per_runner, random_actions=True), local_env_runner=False
        )
        return {"env_steps_per_s": env_runners * steps_per_runner / (time.perf_counter() - start)}
    finally:
        algo.stop()


def network_and_env(environment: str) -> tuple:
    """A fresh copy of the environment's network as the runs build it (TP head included), and one env."""
    env_id, env_config, _ = ENVIRONMENTS[environment]
    env = gym.make(env_id, **env_config)
    spec = build_config("A3C", environment, tp_on=True, iteration_s=0).get_rl_module_spec(
        spaces={DEFAULT_MODULE_ID: (env.observation_space, env.action_space)}
    )
    return spec.build(), env


def measure_compute_ceiling(environment: str, num_envs: int, seconds: float) -> dict[str, float]:
    """The plain-PyTorch ceiling of the environment's network with `num_envs` envs per worker, each loop `seconds`.

    With it, the plain loop that also steps the env and the env's own rate (`references.compute_ceiling`):
    where the env is slow (BipedalWalker) the network-only ceiling leaves it no room.
    """
    env_id, env_config, _ = ENVIRONMENTS[environment]
    module, env = network_and_env(environment)
    return references.compute_ceiling(
        module,
        env.observation_space,
        num_envs,
        NUM_ENV_RUNNERS,
        seconds,
        make_env=lambda: gym.make(env_id, **env_config),
    )


def run_measurement(task: dict) -> dict[str, float]:
    """Body of a child process: start Ray, run one measurement, return its figures."""
    if task["kind"] == "compute_ceiling":
        return measure_compute_ceiling(task["environment"], task["num_envs"], task["seconds"])
    if task["kind"] == "sb3":
        env_id, env_config, preset = ENVIRONMENTS[task["environment"]]
        return references.sb3_a2c(env_id, env_config, preset, task["num_envs"], task["seconds"])
    ray.init(address="local", num_cpus=NUM_ENV_RUNNERS, include_dashboard=False, log_to_driver=False)
    env_runners = task["env_runners"]
    try:
        if task["kind"] == RANDOM_ACTION_SAMPLER:
            return measure_random_action_sampler(task["environment"], task["steps_per_runner"], env_runners)
        return measure_training(
            task["algorithm"], task["environment"], task["tp_on"], task["iterations"], task["iteration_s"], env_runners
        )
    finally:
        ray.shutdown()


def in_fresh_process(task: dict, checkout: Path | None = None) -> dict[str, float]:
    """Run one measurement in a new Python process and return its figures (its last stdout line).

    With `checkout` (another rl-tp checkout, e.g. a `git worktree` of an earlier commit) the
    measurement runs that checkout's code: its `benchmarks/throughput.py`, with its directory
    first on the path of the process and of the Ray workers it starts.
    """
    script, cwd, env = __file__, None, None
    if checkout is not None:
        script, cwd = str(checkout / "benchmarks" / "throughput.py"), str(checkout)
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(checkout), os.environ.get("PYTHONPATH")]))}
    return figures_in_fresh_process(script, task, cwd=cwd, env=env)


def steal_figures(measured: dict[str, dict[str, float]]) -> dict[str, float]:
    """`cpu_steal_share_<side>` of each side that has one: how much of the CPU the hypervisor took meanwhile."""
    return {f"cpu_steal_share_{side}": f["cpu_steal_share"] for side, f in measured.items() if "cpu_steal_share" in f}


def sb3_rate(environment: str, num_envs: int, quick: bool, package_versions: dict[str, str]) -> float | None:
    """SB3's A2C with `num_envs` envs, emitted; None where SB3 cannot express the environment's network."""
    if ENVIRONMENTS[environment][2] not in SB3_PRESETS:
        return None
    seconds = QUICK_REFERENCE_S if quick else 20.0
    sb3 = in_fresh_process({"kind": "sb3", "environment": environment, "num_envs": num_envs, "seconds": seconds})
    emit("sb3_a2c", {"environment": environment, "envs": num_envs, "torch_threads": 1}, sb3, package_versions)
    return sb3["env_steps_per_s"]


def fraction_of(runs: list[dict[str, float]], ceilings: list[dict[str, float]], ceiling_key: str) -> float:
    """Median over rounds of a run's env steps/s over the ceiling measured in the same round."""
    return statistics.median(
        run["env_steps_per_s"] / ceiling[ceiling_key] for run, ceiling in zip(runs, ceilings, strict=True)
    )


def compare_with_baseline(
    baseline: Path, algorithms: list[str], environments: list[str], task_settings: dict, repeats: int, versions_: dict
) -> None:
    """TP on, this checkout against `baseline`'s code, alternating run by run: the speed-up of a change."""
    rows = []
    baseline_commit = checkout_commit(baseline)  # Taken before measuring, as `begin_run` takes this checkout's.
    for environment in environments:
        for algorithm in algorithms:
            task = {"kind": "training", "algorithm": algorithm, "environment": environment, "tp_on": True}
            task.update(task_settings)
            medians = interleaved_medians(
                ["here", "baseline"],
                lambda side, task=task: in_fresh_process(task, baseline if side == "baseline" else None),
                repeats,
            )
            here, base = medians["here"]["env_steps_per_s"], medians["baseline"]["env_steps_per_s"]
            config = {
                "algorithm": algorithm,
                "environment": environment,
                "repeats": repeats,
                "baseline": str(baseline),
                "baseline_commit": baseline_commit,
            }
            config.update(task_settings)
            figures = {"env_steps_per_s_here": here, "env_steps_per_s_baseline": base, "ratio_to_baseline": here / base}
            figures.update(steal_figures(medians))
            emit("throughput_vs_baseline", config, figures, versions_)
            rows.append((algorithm, environment, figures))
    print()
    print(f"{'variant':<10} {'environment':<22} {'here/s':>9} {'baseline/s':>10} {'ratio':>6}")
    for algorithm, environment, f in rows:
        print(
            f"{algorithm:<10} {environment:<22} {f['env_steps_per_s_here']:>9,.0f} "
            f"{f['env_steps_per_s_baseline']:>10,.0f} {f['ratio_to_baseline']:>6.2f}"
        )


def main() -> None:
    parser = benchmark_parser(__doc__, "A3C on CartPole, one short repeat")
    parser.add_argument("--algorithms", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--environments", nargs="+", default=list(ENVIRONMENTS), choices=list(ENVIRONMENTS))
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repeats per variant (median)")
    parser.add_argument("--iterations", type=int, default=3, help="timed iterations per measurement")
    parser.add_argument("--iteration-s", type=float, default=10.0, help="min_time_s_per_iteration")
    parser.add_argument(
        "--baseline",
        type=Path,
        help="another rl-tp checkout (e.g. `git worktree add ../base <commit>`): measure TP on here and there, "
        "alternating, instead of the full table",
    )
    add_label_argument(parser)
    parser.add_argument("--measurement", help=argparse.SUPPRESS)  # Internal: one measurement, in a child process.
    args = parser.parse_args()
    if args.measurement:
        print(json.dumps(run_measurement(json.loads(args.measurement))), flush=True)
        # Ray is shut down and the figures are out. Skip the interpreter's teardown: after APPO on
        # Pong it aborts in Ray's C++ terminate handler (exit -6), which would discard the figures.
        os._exit(0)
    begin_run(args.label)
    environments = ["cartpole"] if args.quick else args.environments
    algorithms = ["A3C"] if args.quick else args.algorithms
    repeats, iterations, iteration_s = (1, 1, 1.0) if args.quick else (args.repeats, args.iterations, args.iteration_s)
    sampler_steps = 2_000 if args.quick else 20_000
    env_runners = QUICK_ENV_RUNNERS if args.quick else NUM_ENV_RUNNERS
    package_versions = versions(["ray", "torch", "gymnasium", "ale-py", "numba", "stable_baselines3"])
    if args.baseline is not None:
        if not (args.baseline / "benchmarks" / "throughput.py").is_file():
            sys.exit(f"throughput.py: --baseline {args.baseline}: not an rl-tp checkout (no benchmarks/throughput.py)")
        settings = {"iterations": iterations, "iteration_s": iteration_s, "env_runners": env_runners}
        compare_with_baseline(args.baseline.resolve(), algorithms, environments, settings, repeats, package_versions)
        return

    rows: list[tuple] = []
    for environment in environments:
        task = {
            "kind": RANDOM_ACTION_SAMPLER,
            "environment": environment,
            "steps_per_runner": sampler_steps,
            "env_runners": env_runners,
        }
        sampler = in_fresh_process(task)["env_steps_per_s"]
        emit(
            RANDOM_ACTION_SAMPLER,
            {"environment": environment, "env_runners": env_runners, "steps_per_runner": sampler_steps},
            {"env_steps_per_s": sampler},
            package_versions,
        )
        sb3_by_k: dict[int, float | None] = {}
        for algorithm in algorithms:
            num_envs = VARIANTS[algorithm][1]
            if num_envs not in sb3_by_k:
                sb3_by_k[num_envs] = sb3_rate(environment, num_envs, args.quick, package_versions)
            task = {
                "kind": "training",
                "algorithm": algorithm,
                "environment": environment,
                "iterations": iterations,
                "iteration_s": iteration_s,
                "env_runners": env_runners,
            }
            ceiling_task = {
                "kind": "compute_ceiling",
                "environment": environment,
                "num_envs": num_envs,
                "seconds": QUICK_REFERENCE_S if args.quick else references.REPEATS_S,
            }
            # The compute ceiling is measured in every round beside the training runs: this machine's
            # speed drifts by up to 2x within minutes (RESULTS.md, session 27), so a fraction is taken
            # round by round, each run against the ceiling measured next to it.
            runs = interleaved_runs(
                ["compute", "off", "on"],
                lambda variant, task=task, ceiling_task=ceiling_task: in_fresh_process(
                    ceiling_task if variant == "compute" else {**task, "tp_on": variant == "on"}
                ),
                repeats,
            )
            medians = medians_of(runs)
            off, on = medians["off"], medians["on"]
            emit(
                "compute_ceiling",
                {
                    "environment": environment,
                    "envs_per_worker": num_envs,
                    "workers": NUM_ENV_RUNNERS,
                    "beside": algorithm,
                    "repeats": repeats,
                },
                medians["compute"],
                package_versions,
            )
            config = {
                "algorithm": algorithm,
                "environment": environment,
                "env_runners": env_runners,
                "envs_per_env_runner": num_envs,
                "repeats": repeats,
                "iterations": iterations,
                "iteration_s": iteration_s,
            }
            figures = {
                "env_steps_per_s_tp_off": off["env_steps_per_s"],
                "env_steps_per_s_tp_on": on["env_steps_per_s"],
                "tp_overhead_ratio": on["env_steps_per_s"] / off["env_steps_per_s"],
                "fraction_of_random_action_sampler_tp_off": off["env_steps_per_s"] / sampler,
                "fraction_of_random_action_sampler_tp_on": on["env_steps_per_s"] / sampler,
                "fraction_of_compute_ceiling_tp_off": fraction_of(runs["off"], runs["compute"], "env_steps_per_s"),
                "fraction_of_compute_ceiling_tp_on": fraction_of(runs["on"], runs["compute"], "env_steps_per_s"),
                "fraction_of_plain_loop_tp_off": fraction_of(runs["off"], runs["compute"], "plain_loop_steps_per_s"),
                "fraction_of_plain_loop_tp_on": fraction_of(runs["on"], runs["compute"], "plain_loop_steps_per_s"),
                "learner_peak_rss_mb_tp_off": off["learner_peak_rss_mb"],
                "learner_peak_rss_mb_tp_on": on["learner_peak_rss_mb"],
                "env_runner_peak_rss_mb_tp_off": off["env_runner_peak_rss_mb"],
                "env_runner_peak_rss_mb_tp_on": on["env_runner_peak_rss_mb"],
                "learner_memory_ratio": on["learner_peak_rss_mb"] / off["learner_peak_rss_mb"],
                "env_runner_memory_ratio": on["env_runner_peak_rss_mb"] / off["env_runner_peak_rss_mb"],
            }
            if sb3_by_k[num_envs] is not None:
                figures["ratio_to_sb3_a2c_tp_on"] = on["env_steps_per_s"] / sb3_by_k[num_envs]
            figures.update(steal_figures({"tp_off": off, "tp_on": on}))
            breakdown = ("learner_process_cpu_cores", "env_runners_cpu_cores", "idle_or_other_cores")
            figures.update(
                {f"time_{key}_tp_on": value for key, value in on.items() if key in breakdown or key.startswith("a3c_")}
            )
            rows.append((algorithm, environment, figures))
            emit("training_throughput", config, figures, package_versions)

    print()
    print(
        f"{'variant':<8} {'environment':<22} {'TP off/s':>10} {'TP on/s':>10} {'on/off':>7} "
        f"{'of compute':>10} {'of plain loop':>13} {'vs SB3':>7} "
        f"{'of sampler':>10} {'mem on/off':>10} {'cores: learner':>14} {'runners':>7} {'idle':>5}"
    )
    for algorithm, environment, f in rows:
        sb3 = f"{f['ratio_to_sb3_a2c_tp_on']:>7.2f}" if "ratio_to_sb3_a2c_tp_on" in f else f"{'-':>7}"
        print(
            f"{algorithm:<8} {environment:<22} "
            f"{f['env_steps_per_s_tp_off']:>10,.0f} {f['env_steps_per_s_tp_on']:>10,.0f} "
            f"{f['tp_overhead_ratio']:>7.3f} {f['fraction_of_compute_ceiling_tp_on']:>10.2f} "
            f"{f['fraction_of_plain_loop_tp_on']:>13.2f} {sb3} "
            f"{f['fraction_of_random_action_sampler_tp_on']:>10.2f} "
            f"{f['learner_memory_ratio']:>10.3f} {f['time_learner_process_cpu_cores_tp_on']:>14.2f} "
            f"{f['time_env_runners_cpu_cores_tp_on']:>7.2f} {f['time_idle_or_other_cores_tp_on']:>5.2f}"
        )


if __name__ == "__main__":
    main()
