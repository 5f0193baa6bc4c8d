"""`python -m rl_tp.analyze STUDY_DIR`: the same as `rl-tp analyze STUDY_DIR` (see rl_tp/cli/analyze.py)."""

import sys

from rl_tp.cli.analyze import build_parser as _build_parser
from rl_tp.cli.analyze import main as _main
from rl_tp.cli.common import BAD_INPUT as BAD_INPUT_EXIT

PROG = "python -m rl_tp.analyze"


def build_parser():
    return _build_parser(PROG)


def main(argv: list[str] | None = None) -> int:
    return _main(argv, prog=PROG)


__all__ = ["BAD_INPUT_EXIT", "build_parser", "main"]

if __name__ == "__main__":
    sys.exit(main())
