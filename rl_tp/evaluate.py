"""`python -m rl_tp.evaluate CHECKPOINT`: watch a trained agent and its TP head.

Restores the checkpoint of any of the project's algorithms (A3C, PPO,
IMPALA, APPO; with or without TP), plays `--episodes` episodes on the
environment it was trained on, greedily (`--greedy`, default) or sampling
(`--explore`), prints mean +- std return, episode lengths and, for
Pommerman, win/loss/tie rates, and with `--gif PATH` writes the first episode
as a GIF with the TP prediction drawn as a bar beside it.

Loading a checkpoint unpickles it: only evaluate checkpoints you trust.
Bad input is one line, `error: PATH: problem`, and exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import List, Optional

from rl_tp.analysis.errors import AnalysisError

BAD_INPUT_EXIT = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:
        self.exit(BAD_INPUT_EXIT, f"error: {self.prog}: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m rl_tp.evaluate", description="Play a checkpoint's policy and show its TP head.")
    parser.add_argument("checkpoint", type=Path, help="an RLlib checkpoint folder, e.g. <trial>/checkpoint_000004")
    parser.add_argument("--episodes", type=int, default=5, help="episodes to play (default 5)")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--explore", dest="explore", action="store_true", help="sample actions from the policy")
    mode.add_argument("--greedy", dest="explore", action="store_false", help="take the most likely action (default)")
    parser.add_argument("--gif", type=Path, help="write the first episode as a GIF here")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0; then +1 per episode)")
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    if args.episodes < 1:
        print(f"error: --episodes: must be >= 1, got {args.episodes}", file=sys.stderr)
        return BAD_INPUT_EXIT
    from rl_tp.analysis.evaluation import evaluation_lines
    from rl_tp.analysis.gif import write_gif
    from rl_tp.analysis.rollout import play, restore

    try:
        agent = restore(args.checkpoint)
        rollouts = play(agent, args.episodes, explore=args.explore, seed=args.seed, record_first=args.gif is not None)
        print(f"{agent.algorithm} on {agent.env_id} ({'explore' if args.explore else 'greedy'}), "
              f"TP head: {'yes' if agent.has_tp_head else 'no'}")
        for line in evaluation_lines(rollouts):
            print(line)
        if args.gif is not None:
            print(f"wrote {write_gif(rollouts[0], args.gif)}")
    except AnalysisError as error:
        print(error.one_line(), file=sys.stderr)
        return BAD_INPUT_EXIT
    return 0


if __name__ == "__main__":
    sys.exit(main())
