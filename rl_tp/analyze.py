"""`python -m rl_tp.analyze STUDY_DIR`: the same as `rl-tp analyze STUDY_DIR` (see rl_tp/cli/analyze.py).

Kept only so that `python -m rl_tp.analyze` keeps working. May import: `rl_tp.cli`.
"""

import sys

from rl_tp.cli import python_m
from rl_tp.cli.common import BAD_INPUT as BAD_INPUT_EXIT

build_parser, main = python_m("analyze")

__all__ = ["BAD_INPUT_EXIT", "build_parser", "main"]

if __name__ == "__main__":
    sys.exit(main())
