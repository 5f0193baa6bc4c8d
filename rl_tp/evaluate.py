"""`python -m rl_tp.evaluate CHECKPOINT`: the same as `rl-tp evaluate CHECKPOINT` (see rl_tp/cli/evaluate.py)."""

import sys

from rl_tp.cli.common import BAD_INPUT as BAD_INPUT_EXIT
from rl_tp.cli.evaluate import build_parser as _build_parser
from rl_tp.cli.evaluate import main as _main

PROG = "python -m rl_tp.evaluate"


def build_parser():
    return _build_parser(PROG)


def main(argv: list[str] | None = None) -> int:
    return _main(argv, prog=PROG)


__all__ = ["BAD_INPUT_EXIT", "build_parser", "main"]

if __name__ == "__main__":
    sys.exit(main())
