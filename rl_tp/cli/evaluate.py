"""`rl-tp evaluate CHECKPOINT|TRIAL|STUDY` (also `python -m rl_tp.evaluate`): watch a trained agent and its TP head.

Restores the checkpoint of any of the project's algorithms (A3C, PPO,
IMPALA, APPO; with or without TP): a `checkpoint_NNNNNN` folder, a trial
folder (its latest checkpoint) or a study folder (the latest checkpoint of
any of its trials). Plays `--episodes` episodes on the environment it was
trained on, greedily (`--greedy`, default) or sampling (`--explore`), prints
mean +- std return, episode lengths and, for Pommerman, win/loss/tie rates,
and with `--gif PATH` writes the first episode as a GIF with the TP
prediction drawn as a bar beside it.

Loading a checkpoint unpickles it: only evaluate checkpoints you trust.
Bad input is one line, `error: PATH: problem`, and exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import List, Optional

from rl_tp.cli.common import BAD_INPUT, OK, OneLineParser, absolute, guarded

PROG = "rl-tp evaluate"
CHECKPOINT_MARKER = "rllib_checkpoint.json"


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    parser = OneLineParser(prog=prog, description="Play a checkpoint's policy and show its TP head.")
    parser.add_argument("checkpoint", type=Path, help="a checkpoint folder (<trial>/checkpoint_000004), a trial folder or a study folder (its latest checkpoint)")
    parser.add_argument("--episodes", type=int, default=5, help="episodes to play (default 5)")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--explore", dest="explore", action="store_true", help="sample actions from the policy")
    mode.add_argument("--greedy", dest="explore", action="store_false", help="take the most likely action (default)")
    parser.add_argument("--gif", type=Path, help="write the first episode as a GIF here")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0; then +1 per episode)")
    return parser


def resolve_checkpoint(path: Path) -> Path:
    """A checkpoint folder as is; a trial folder -> its latest checkpoint; a study folder -> the newest of its trials'."""
    from rl_tp.analysis.errors import AnalysisError
    from rl_tp.analysis.study import PARAMS_FILE, latest_checkpoint

    if not path.is_dir() or (path / CHECKPOINT_MARKER).exists():
        return path  # restore() names what is wrong with a path that is not a folder.
    if (path / PARAMS_FILE).exists():
        found = latest_checkpoint(path)
        if found is None:
            raise AnalysisError(path, "is a trial folder without a checkpoint yet (Tune writes one every checkpoint.frequency iterations and at the end)")
        return found
    trials = sorted(p for p in path.iterdir() if p.is_dir() and (p / PARAMS_FILE).exists())
    if not trials:
        raise AnalysisError(path, f"is not an RLlib algorithm checkpoint (no {CHECKPOINT_MARKER}); pass a trial's checkpoint_NNNNNN folder, a trial folder or a study folder")
    found = [c for c in map(latest_checkpoint, trials) if c is not None]
    if not found:
        raise AnalysisError(path, "is a study folder whose trials have no checkpoint yet")
    return max(found, key=lambda c: ((c / CHECKPOINT_MARKER).stat().st_mtime, str(c)))


def main(argv: Optional[List[str]] = None, prog: str = PROG) -> int:
    args = build_parser(prog).parse_args(argv)
    if args.episodes < 1:
        print(f"error: --episodes: must be >= 1, got {args.episodes}", file=sys.stderr)
        return BAD_INPUT

    def run() -> int:
        from rl_tp.analysis.evaluation import evaluation_lines
        from rl_tp.analysis.rollout import play, restore

        given = absolute(args.checkpoint)
        checkpoint = resolve_checkpoint(given)
        if args.gif is not None:
            from rl_tp._extras import require

            require("analysis")
        agent = restore(checkpoint)
        if checkpoint != given:
            print(f"checkpoint: {checkpoint}")
        rollouts = play(agent, args.episodes, explore=args.explore, seed=args.seed, record_first=args.gif is not None)
        print(f"{agent.algorithm} on {agent.env_id} ({'explore' if args.explore else 'greedy'}), "
              f"TP head: {'yes' if agent.has_tp_head else 'no'}")
        for line in evaluation_lines(rollouts):
            print(line)
        if args.gif is not None:
            from rl_tp.analysis.gif import write_gif

            print(f"wrote {write_gif(rollouts[0], absolute(args.gif))}")
        return OK

    return guarded(run)
