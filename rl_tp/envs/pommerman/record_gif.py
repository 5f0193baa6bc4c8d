"""Command line: record one game as a GIF.

``python -m rl_tp.envs.pommerman.record_gif --out docs/pommerman_rule_based.gif --seed 10``
plays a rule-based agent (agent 0, blue) against the rule-based opponent (agent 1, red).
Scripted agents only: a trained agent's game, with its TP prediction as a bar, is
``rl-tp evaluate CHECKPOINT --gif PATH`` (docs/pommerman.md, "Watch a trained agent").
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from .agents import OPPONENTS, make_opponent
from .game import play_game
from .render import save_gif


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Record a GIF of one mini Pommerman game.")
    parser.add_argument("--out", default="docs/pommerman_rule_based.gif")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--player", default="rule_based", choices=sorted(OPPONENTS), help="agent 0")
    parser.add_argument("--opponent", default="rule_based", choices=sorted(OPPONENTS), help="agent 1")
    parser.add_argument("--tile", type=int, default=24)
    args = parser.parse_args(argv)
    states, _, rewards = play_game([make_opponent(args.player), make_opponent(args.opponent)], seed=args.seed)
    save_gif(states, args.out, tile=args.tile)
    print(f"wrote {args.out}: {len(states) - 1} steps, rewards {rewards}")


if __name__ == "__main__":
    main()
