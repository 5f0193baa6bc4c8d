"""Training throughput with TP off and on, its overhead ratio, memory, and the random-action ceiling.

For each algorithm (A3C, IMPALA, APPO, PPO) and environment (CartPole, Pong
with the paper's network, Mini Pommerman against the rule-based opponent) it
builds the algorithm with 2 EnvRunners, warms up one iteration, then measures
env steps per second of wall time over the next iterations, TP off and on
interleaved (off, on, off, on, ...), median of the repeats. It reports the TP
overhead ratio (on / off), where the time goes (RLlib's own timers), peak
resident memory of the Learner and of one EnvRunner, and each figure as a
fraction of the ceiling: the same EnvRunners stepping the same wrapped
environment with random actions and no learning.

    python benchmarks/throughput.py            # every algorithm x environment, 3 repeats
    python benchmarks/throughput.py --quick    # A3C on CartPole, one repeat (CI checks its JSON)
"""

from __future__ import annotations

import argparse
import resource
import time
from typing import Dict, List

import ray
from benchlib import emit, interleaved_medians, versions
from ray.rllib.algorithms.appo import APPOConfig
from ray.rllib.algorithms.impala import IMPALAConfig
from ray.rllib.algorithms.ppo import PPOConfig

import rl_tp
from rl_tp.algorithms import A3CConfig
from rl_tp.models import apply_network_preset

NUM_ENV_RUNNERS = 2
ALGORITHMS = {"A3C": A3CConfig, "IMPALA": IMPALAConfig, "APPO": APPOConfig, "PPO": PPOConfig}
ENVIRONMENTS = {
    "cartpole": ("CartPole-v1", {}, "default"),
    "pong": ("rl_tp/PaperAtari-v0", {"game": "Pong"}, "paper_atari"),
    "pommerman_rule_based": ("rl_tp/MiniPommerman-v0", {"opponent": "rule_based"}, "paper_pommerman"),
}
# Timers RLlib reports per iteration (seconds); each algorithm reports some of them.
TIMERS = ("env_runner_sampling_timer", "learner_update_timer", "synch_weights", "training_step")


def build_config(algorithm: str, environment: str, tp_on: bool, iteration_s: float):
    env_id, env_config, preset = ENVIRONMENTS[environment]
    config = (
        ALGORITHMS[algorithm]()
        .environment(env_id, env_config=env_config)
        .env_runners(num_env_runners=NUM_ENV_RUNNERS)
        .learners(num_learners=0)
        .reporting(min_time_s_per_iteration=iteration_s)
    )
    if preset != "default":
        config = config.rl_module(model_config={"max_seq_len": 20})
    config = apply_network_preset(config, preset)
    return rl_tp.with_terminal_prediction(config, tp_coeff=0.5 if tp_on else 0.0)


def peak_rss_mb() -> float:
    """Peak resident memory of the calling process (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def measure_training(algorithm: str, environment: str, tp_on: bool, iterations: int, iteration_s: float) -> Dict[str, float]:
    algo = build_config(algorithm, environment, tp_on, iteration_s).build_algo()
    try:
        result = algo.train()  # Warm-up: actors started, first weights synced.
        start_steps, start = result["num_env_steps_sampled_lifetime"], time.perf_counter()
        timers: Dict[str, float] = {}
        for _ in range(iterations):
            result = algo.train()
            for name in TIMERS:
                if name in result.get("timers", {}):
                    timers[name] = timers.get(name, 0.0) + float(result["timers"][name])
        wall = time.perf_counter() - start
        figures = {"env_steps_per_s": (result["num_env_steps_sampled_lifetime"] - start_steps) / wall}
        figures.update({f"{name}_fraction": total / wall for name, total in timers.items()})
        if "a3c" in result:  # A3C's own breakdown: per-rollout time on a worker, and updates applied.
            for key in ("updates_per_s", "worker_sample_s", "worker_gradient_s"):
                figures[f"a3c_{key}"] = float(result["a3c"][key])
        figures["learner_peak_rss_mb"] = max(call.get() for call in algo.learner_group.foreach_learner(lambda _: peak_rss_mb()))
        figures["env_runner_peak_rss_mb"] = max(algo.env_runner_group.foreach_env_runner(lambda _: peak_rss_mb(), local_env_runner=False))
        return figures
    finally:
        algo.stop()


def measure_ceiling(environment: str, steps_per_runner: int) -> float:
    """Env steps/s of the same EnvRunners with random actions: the most training could reach here."""
    algo = build_config("PPO", environment, tp_on=False, iteration_s=0).build_algo()
    try:
        group = algo.env_runner_group
        group.foreach_env_runner(lambda er: er.sample(num_timesteps=100, random_actions=True), local_env_runner=False)
        start = time.perf_counter()
        group.foreach_env_runner(lambda er: er.sample(num_timesteps=steps_per_runner, random_actions=True), local_env_runner=False)
        return NUM_ENV_RUNNERS * steps_per_runner / (time.perf_counter() - start)
    finally:
        algo.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="A3C on CartPole, one short repeat")
    parser.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS), choices=list(ALGORITHMS))
    parser.add_argument("--environments", nargs="+", default=list(ENVIRONMENTS), choices=list(ENVIRONMENTS))
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repeats per variant (median)")
    parser.add_argument("--iterations", type=int, default=3, help="timed iterations per measurement")
    parser.add_argument("--iteration-s", type=float, default=10.0, help="min_time_s_per_iteration")
    args = parser.parse_args()
    environments = ["cartpole"] if args.quick else args.environments
    algorithms = ["A3C"] if args.quick else args.algorithms
    repeats, iterations, iteration_s = (1, 1, 1.0) if args.quick else (args.repeats, args.iterations, args.iteration_s)
    ceiling_steps = 2_000 if args.quick else 20_000
    package_versions = versions(["ray", "torch", "gymnasium", "ale-py", "numba"])

    ray.init(address="local", num_cpus=NUM_ENV_RUNNERS, include_dashboard=False, log_to_driver=False)
    rows: List[tuple] = []
    for environment in environments:
        ceiling = measure_ceiling(environment, ceiling_steps)
        emit("ceiling", {"environment": environment, "env_runners": NUM_ENV_RUNNERS, "steps_per_runner": ceiling_steps}, {"env_steps_per_s": ceiling}, package_versions)
        for algorithm in algorithms:
            medians = interleaved_medians(
                ["off", "on"], lambda variant: measure_training(algorithm, environment, variant == "on", iterations, iteration_s), repeats
            )
            off, on = medians["off"], medians["on"]
            config = {"algorithm": algorithm, "environment": environment, "env_runners": NUM_ENV_RUNNERS, "repeats": repeats, "iterations": iterations}
            figures = {
                "env_steps_per_s_tp_off": off["env_steps_per_s"],
                "env_steps_per_s_tp_on": on["env_steps_per_s"],
                "tp_overhead_ratio": on["env_steps_per_s"] / off["env_steps_per_s"],
                "fraction_of_ceiling_tp_off": off["env_steps_per_s"] / ceiling,
                "fraction_of_ceiling_tp_on": on["env_steps_per_s"] / ceiling,
                "learner_peak_rss_mb_tp_off": off["learner_peak_rss_mb"],
                "learner_peak_rss_mb_tp_on": on["learner_peak_rss_mb"],
                "env_runner_peak_rss_mb_tp_off": off["env_runner_peak_rss_mb"],
                "env_runner_peak_rss_mb_tp_on": on["env_runner_peak_rss_mb"],
                "learner_memory_ratio": on["learner_peak_rss_mb"] / off["learner_peak_rss_mb"],
            }
            figures.update({f"time_{key}_tp_on": value for key, value in on.items() if key.endswith("_fraction") or key.startswith("a3c_")})
            rows.append((algorithm, environment, figures))
            emit("training_throughput", config, figures, package_versions)
    ray.shutdown()

    print()
    print(f"{'algorithm':<8} {'environment':<22} {'TP off/s':>10} {'TP on/s':>10} {'on/off':>7} {'of ceiling':>10} {'mem on/off':>10}")
    for algorithm, environment, f in rows:
        print(
            f"{algorithm:<8} {environment:<22} {f['env_steps_per_s_tp_off']:>10,.0f} {f['env_steps_per_s_tp_on']:>10,.0f} "
            f"{f['tp_overhead_ratio']:>7.3f} {f['fraction_of_ceiling_tp_on']:>10.2f} {f['learner_memory_ratio']:>10.3f}"
        )


if __name__ == "__main__":
    main()
