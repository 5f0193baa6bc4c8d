"""`rl-tp evaluate CHECKPOINT|TRIAL|STUDY` (also `python -m rl_tp.evaluate`): watch a trained agent and its TP head.

Restores the checkpoint of any of the project's algorithms (A3C, PPO,
IMPALA, APPO; with or without TP): a `checkpoint_NNNNNN` folder, a trial
folder (its latest checkpoint) or a study folder (the latest checkpoint of
any of its trials). Plays `--episodes` episodes per setting on the
environment it was trained on: each `--mode` (greedy, sampled) and, on Mini
Pommerman, against each `--opponent` (default: the one it trained against).
Prints mean +- std return, episode lengths and, for Pommerman, win/loss/tie
rates per setting, writes them as JSON (`--out`, default beside the
checkpoint), and with `--gif PATH` writes the first game as a GIF with the
TP prediction drawn as a bar beside it.

Loading a checkpoint unpickles it: only evaluate checkpoints you trust.
Bad input is one line, `error: PATH: problem`, and exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rl_tp.cli.common import BAD_INPUT, OK, OneLineParser, absolute, guarded

PROG = "rl-tp evaluate"


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    parser = OneLineParser(prog=prog, description="Play a checkpoint's policy and show its TP head.")
    parser.add_argument(
        "checkpoint",
        type=Path,
        help=(
            "a checkpoint folder (<trial>/checkpoint_000004), a trial folder or a study folder (its latest checkpoint)"
        ),
    )
    parser.add_argument(
        "--episodes", type=int, help="episodes (games) per setting (default 200 on Mini Pommerman, 5 elsewhere)"
    )
    parser.add_argument(
        "--mode",
        nargs="+",
        default=["greedy"],
        metavar="MODE",
        help="greedy: the most likely action (default); sampled: drawn from the policy; both: --mode greedy sampled",
    )
    parser.add_argument(
        "--opponent",
        nargs="+",
        default=[],
        metavar="NAME",
        help=(
            "Mini Pommerman only: play against these opponents "
            "(static, random, rule_based; default: the one it trained against)"
        ),
    )
    parser.add_argument(
        "--out",
        type=Path,
        help="write the results as JSON here (default: evaluation_<checkpoint>.json beside the checkpoint)",
    )
    parser.add_argument("--gif", type=Path, help="write the first game (first opponent, first mode) as a GIF here")
    parser.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the first episode (default 0; then +1 per episode, the same seeds in every setting)",
    )
    return parser


def resolve_checkpoint(path: Path) -> Path:
    """A checkpoint folder as is; a trial folder -> its latest checkpoint; a study folder -> the newest of
    its trials'."""
    from rl_tp.analysis.errors import AnalysisError
    from rl_tp.analysis.study import CHECKPOINT_MARKER, PARAMS_FILE, latest_checkpoint

    if not path.exists():
        raise AnalysisError(path, "does not exist")  # Here, not in restore(): before torch and RLlib are imported.
    if not path.is_dir() or (path / CHECKPOINT_MARKER).exists():
        return path  # restore() names what is wrong with a path that is not a folder.
    if (path / PARAMS_FILE).exists():
        found = latest_checkpoint(path)
        if found is None:
            raise AnalysisError(
                path,
                "is a trial folder without a checkpoint yet "
                "(Tune writes one every checkpoint.frequency iterations and at the end)",
            )
        return found
    trials = sorted(p for p in path.iterdir() if p.is_dir() and (p / PARAMS_FILE).exists())
    if not trials:
        raise AnalysisError(
            path,
            f"is not an RLlib algorithm checkpoint (no {CHECKPOINT_MARKER}); "
            "pass a trial's checkpoint_NNNNNN folder, a trial folder or a study folder",
        )
    found = [c for c in map(latest_checkpoint, trials) if c is not None]
    if not found:
        raise AnalysisError(path, "is a study folder whose trials have no checkpoint yet")
    return max(found, key=lambda c: ((c / CHECKPOINT_MARKER).stat().st_mtime, str(c)))


def main(argv: list[str] | None = None, prog: str = PROG) -> int:
    args = build_parser(prog).parse_args(argv)
    if args.episodes is not None and args.episodes < 1:
        print(f"error: --episodes: must be >= 1, got {args.episodes}", file=sys.stderr)
        return BAD_INPUT

    def run() -> int:
        given = absolute(args.checkpoint)
        checkpoint = resolve_checkpoint(given)
        # Playing imports torch and RLlib: only once the path is a checkpoint's (a wrong one is answered at once).
        from rl_tp.analysis.evaluation import (
            default_record_path,
            evaluate,
            evaluation_lines,
            setting_header,
            write_record,
        )
        from rl_tp.analysis.rollout import restore

        if args.gif is not None:
            from rl_tp._extras import require

            require("analysis")
        agent = restore(checkpoint)
        if checkpoint != given:
            print(f"checkpoint: {checkpoint}")
        evaluations = evaluate(
            agent, args.opponent, args.mode, args.episodes, seed=args.seed, record_first=args.gif is not None
        )
        for index, evaluation in enumerate(evaluations):
            print(("\n" if index else "") + setting_header(agent, evaluation))
            for line in evaluation_lines(evaluation.rollouts):
                print(line)
        out = absolute(args.out) if args.out is not None else default_record_path(checkpoint)
        print(f"\nwrote {write_record(out, checkpoint, agent, evaluations, args.seed)}")
        if args.gif is not None:
            from rl_tp.analysis.gif import write_gif

            print(f"wrote {write_gif(evaluations[0].rollouts[0], absolute(args.gif))}")
        return OK

    return guarded(run)
