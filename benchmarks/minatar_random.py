"""Random play on MinAtar's five games: the mean return and episode length of uniformly random actions.

It is the floor of "learns the game": a study's baseline learns a game when its final
return is well above this (issue 24), and `benchmarks/learning.py --random-scores FILE`
uses it as the zero of its normalised scores. Each game is played through rl-tp's own env,
`rl_tp/MinAtar-v0`, with the env config of the study files (`max_episode_steps` 10,000;
MinAtar's sticky actions, difficulty ramping and the minimal action set, the env's
defaults), one action drawn uniformly from the game's action set per step.

Episodes are played in blocks of 100 (after the first `--min-episodes`) until the standard
error of the mean return is below `--relative-se` (5%) of the mean, or a cap is reached
(`--max-episodes` episodes or `--max-steps` env steps per game, checked after each
episode). `--episodes N` plays exactly N instead. The first reset of a game is seeded
(`--seed`), and so is the action draw, so a seed gives the same figures. One JSON line per
game (benchlib's row, with the measured commit; `seconds` is wall time, `cpu_seconds` this
process's CPU time), then a table. At full size it takes under a minute of one core's time
(Freeway's 2M steps most of it).

    python benchmarks/minatar_random.py [--seed 0] [--games breakout ...] | grep '^{' > minatar_random_<date>.jsonl
    python benchmarks/minatar_random.py --quick      # 5 episodes per game, for the test suite
"""

from __future__ import annotations

import argparse
import math
import time

import gymnasium as gym
import numpy as np
from benchlib import add_label_argument, begin_run, benchmark_parser, emit, versions

from rl_tp.envs import MINATAR_ENV_ID
from rl_tp.envs.minatar import MINATAR_GAMES

ENV_CONFIG = {"max_episode_steps": 10_000}
"""The env config of the MinAtar study files besides the game (tune_configs/minatar_games*.yaml)."""
BLOCK = 100
"""Episodes between two checks of the stopping rule."""
MIN_EPISODES = 100
MAX_EPISODES = 20_000
MAX_STEPS = 2_000_000
"""Per game. Freeway's episodes last 2,500 steps, so it stops at this cap (800 episodes)."""
RELATIVE_SE = 0.05
QUICK_EPISODES = 5
POLICY = "uniform over the game's action set (the minimal set, the env's default)"


def play_episode(env: gym.Env, rng: np.random.Generator, seed: int | None) -> tuple[float, int]:
    """One episode of uniformly random actions: its return and length."""
    env.reset(seed=seed)
    actions = env.action_space.n
    total, length, done = 0.0, 0, False
    while not done:
        _, reward, terminated, truncated, _ = env.step(int(rng.integers(actions)))
        total += reward
        length += 1
        done = terminated or truncated
    return total, length


def relative_se(returns: list[float]) -> float | None:
    """The standard error of the mean over the mean; None while it is undefined (fewer than 2, or a mean of 0)."""
    if len(returns) < 2:
        return None
    mean = float(np.mean(returns))
    sem = float(np.std(returns, ddof=1)) / math.sqrt(len(returns))
    return sem / abs(mean) if mean != 0 else None


def play_game(game: str, seed: int, args: argparse.Namespace) -> tuple[list[float], list[int], str]:
    """Random play on one game until the stopping rule (or `args.episodes`): returns, lengths and why it stopped."""
    env = gym.make(MINATAR_ENV_ID, game=game, **ENV_CONFIG)
    rng = np.random.default_rng(seed)
    returns, lengths = [], []
    while True:
        episode_return, length = play_episode(env, rng, seed if not returns else None)
        returns.append(episode_return)
        lengths.append(length)
        count = len(returns)
        if args.episodes is not None:
            if count >= args.episodes:
                return returns, lengths, f"fixed: {args.episodes} episodes"
            continue
        if count >= args.max_episodes:
            return returns, lengths, f"cap: {args.max_episodes} episodes"
        if sum(lengths) >= args.max_steps:
            return returns, lengths, f"cap: {args.max_steps} env steps"
        if count >= args.min_episodes and (count - args.min_episodes) % BLOCK == 0:
            ratio = relative_se(returns)
            if ratio is not None and ratio < args.relative_se:
                return returns, lengths, f"standard error below {args.relative_se:.0%} of the mean"


def figures(returns: list[float], lengths: list[int], seconds: float, cpu_seconds: float) -> dict:
    values, steps = np.asarray(returns, dtype=float), np.asarray(lengths, dtype=float)
    many = values.size > 1
    return {
        "episodes": int(values.size),
        "env_steps": int(steps.sum()),
        "return_mean": float(values.mean()),
        "return_std": float(values.std(ddof=1)) if many else None,
        "return_sem": float(values.std(ddof=1) / math.sqrt(values.size)) if many else None,
        "return_sem_relative": relative_se(returns),
        "return_min": float(values.min()),
        "return_max": float(values.max()),
        "length_mean": float(steps.mean()),
        "length_std": float(steps.std(ddof=1)) if many else None,
        "seconds": round(seconds, 2),
        "cpu_seconds": round(cpu_seconds, 2),
    }


def main() -> None:
    parser = benchmark_parser(__doc__, f"{QUICK_EPISODES} episodes per game")
    parser.add_argument("--games", nargs="+", default=list(MINATAR_GAMES), choices=list(MINATAR_GAMES))
    parser.add_argument("--seed", type=int, default=0, help="seeds each game's first reset and the action draw")
    parser.add_argument("--episodes", type=int, default=None, help="play exactly this many episodes per game")
    parser.add_argument("--min-episodes", type=int, default=MIN_EPISODES)
    parser.add_argument("--max-episodes", type=int, default=MAX_EPISODES, help="cap per game")
    parser.add_argument("--max-steps", type=int, default=MAX_STEPS, help="cap per game, in env steps")
    parser.add_argument(
        "--relative-se", type=float, default=RELATIVE_SE, help="stop when the standard error is below this share"
    )
    add_label_argument(parser)
    args = parser.parse_args()
    if args.quick:
        args.episodes = QUICK_EPISODES
    begin_run(args.label)
    package_versions = versions(["numpy", "gymnasium", "MinAtar"])
    rows = []
    for game in args.games:
        start, cpu_start = time.perf_counter(), time.process_time()
        returns, lengths, stopped = play_game(game, args.seed, args)
        seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - cpu_start
        config = {
            "env_id": MINATAR_ENV_ID,
            "env_config": {"game": game, **ENV_CONFIG},
            "game": game,
            "policy": POLICY,
            "seed": args.seed,
            "stopped": stopped,
        }
        rows.append(emit("minatar_random", config, figures(returns, lengths, seconds, cpu_seconds), package_versions))
    print()
    print(f"{'game':<15} {'episodes':>8} {'return':>16} {'SE/mean':>8} {'length':>8}  stopped")
    for row in rows:
        f = row["figures"]
        sem = "-" if f["return_sem"] is None else f"{f['return_sem']:.3f}"
        share = "-" if f["return_sem_relative"] is None else f"{f['return_sem_relative']:.1%}"
        print(
            f"{row['config']['game']:<15} {f['episodes']:>8,} {f['return_mean']:>8.3f} ± {sem:<5} {share:>8} "
            f"{f['length_mean']:>8.1f}  {row['config']['stopped']}"
        )


if __name__ == "__main__":
    main()
