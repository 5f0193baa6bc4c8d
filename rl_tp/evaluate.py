"""`python -m rl_tp.evaluate CHECKPOINT`: the same as `rl-tp evaluate CHECKPOINT` (see rl_tp/cli/evaluate.py).

Kept only so that `python -m rl_tp.evaluate` keeps working. May import: `rl_tp.cli`.
"""

import sys

from rl_tp.cli import python_m
from rl_tp.cli.common import BAD_INPUT as BAD_INPUT_EXIT

build_parser, main = python_m("evaluate")

__all__ = ["BAD_INPUT_EXIT", "build_parser", "main"]

if __name__ == "__main__":
    sys.exit(main())
