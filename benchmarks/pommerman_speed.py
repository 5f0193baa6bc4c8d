"""Mini Pommerman speed: env steps/s against each opponent, and reset time.

Prints one JSON line per measurement, then a short table. ``--quick`` runs in seconds
(for CI, which checks the JSON); the full mode reports the median of 3 repeats.
Single process; the gymnasium env class is stepped directly (no gym.make wrappers), and
episodes that end are reset inside the timed loop, so resets are part of the step figure.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from benchlib import benchmark_parser, emit, parse_and_begin, versions

from rl_tp.envs.pommerman import MiniPommermanEnv


def package_versions() -> dict:
    return versions(["numpy", "numba"])


def steps_per_second(opponent: str, steps: int, seed: int) -> float:
    """Learner actions drawn uniformly (pre-drawn, so they cost nothing in the loop)."""
    env = MiniPommermanEnv(opponent=opponent)
    env.reset(seed=seed)
    actions = np.random.default_rng(seed).integers(6, size=steps).tolist()
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def reset_ms(resets: int, seed: int) -> float:
    env = MiniPommermanEnv(opponent="rule_based")
    env.reset(seed=seed)
    start = time.perf_counter()
    for _ in range(resets):
        env.reset()
    return 1000 * (time.perf_counter() - start) / resets


def main() -> None:
    parser = benchmark_parser(__doc__, "a few seconds, one repeat")
    args = parse_and_begin(parser)
    steps, resets, repeats = (5_000, 200, 1) if args.quick else (200_000, 5_000, 3)
    # Warm up (numba loads or compiles its kernels on first call).
    for opponent in ("static", "random", "rule_based"):
        steps_per_second(opponent, 200, seed=0)
    rows = []
    for opponent in ("static", "random", "rule_based"):
        figure = statistics.median(steps_per_second(opponent, steps, seed=r) for r in range(repeats))
        rows.append(
            ("env_step", {"opponent": opponent, "steps": steps, "repeats": repeats}, {"steps_per_s": round(figure, 1)})
        )
    figure = statistics.median(reset_ms(resets, seed=r) for r in range(repeats))
    rows.append(("env_reset", {"resets": resets, "repeats": repeats}, {"reset_ms": round(figure, 4)}))
    for name, config, figures in rows:
        emit(name, config, figures, package_versions())
    print()
    print(f"{'benchmark':<12} {'config':<22} figure")
    for name, config, figures in rows:
        label = config.get("opponent", "")
        ((key, value),) = figures.items()
        print(
            f"{name:<12} {label:<22} {value:>12,.1f} {key}"
            if key == "steps_per_s"
            else f"{name:<12} {label:<22} {value:>12.3f} {key}"
        )


if __name__ == "__main__":
    main()
