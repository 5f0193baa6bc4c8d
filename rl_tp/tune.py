"""`python -m rl_tp.tune STUDY.yaml`: run a whole TP study with Ray Tune.

Bad input is answered with one line, `error: FILE: KEY (line N): message;
allowed: ...`, and exit status 2, before Ray is started. See the README's
"Running studies" section for the YAML schema.
"""

from __future__ import annotations

import argparse
import sys
from typing import List, Optional

from rl_tp.experiment.errors import StudyError
from rl_tp.experiment.runner import RunOptions, main_with_options

BAD_INPUT_EXIT = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # One line and status 2, like every other bad input.
        self.exit(BAD_INPUT_EXIT, f"error: {self.prog}: {message}; allowed: see `{self.prog} --help`\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m rl_tp.tune", description="Run a Terminal Prediction study described by a YAML file.")
    parser.add_argument("config", help="study YAML file (see tune_configs/)")
    parser.add_argument("--dry-run", action="store_true", help="validate, list the trials and exit without starting Ray")
    parser.add_argument("--resume", action="store_true", help="continue an interrupted study from its last checkpoints")
    parser.add_argument("--address", help="join this Ray cluster (default: RAY_ADDRESS, else start a local Ray)")
    parser.add_argument("--storage-path", help="where study folders go: a shared path or URI (default: ./results)")
    parser.add_argument("--name", help="study folder name (default: the file's `name`, else its stem)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help="override a study key, e.g. --set tp.coeff=0.75 (repeatable)")
    parser.add_argument("--dashboard-host", default="127.0.0.1", help="interface for a local Ray's dashboard (default 127.0.0.1 only)")
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    options = RunOptions(
        overrides=args.overrides,
        dry_run=args.dry_run,
        resume=args.resume,
        address=args.address,
        storage_path=args.storage_path,
        name=args.name,
        dashboard_host=args.dashboard_host,
    )
    try:
        return main_with_options(args.config, options)
    except StudyError as error:
        print(error.one_line(), file=sys.stderr)
        return BAD_INPUT_EXIT


if __name__ == "__main__":
    sys.exit(main())
