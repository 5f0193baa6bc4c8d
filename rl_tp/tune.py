"""`python -m rl_tp.tune STUDY.yaml`: the same as `rl-tp tune STUDY.yaml` (see rl_tp/cli/tune.py).

Kept only so that `python -m rl_tp.tune` keeps working. May import: `rl_tp.cli`.
"""

import sys

from rl_tp.cli import python_m
from rl_tp.cli.common import BAD_INPUT as BAD_INPUT_EXIT

build_parser, main = python_m("tune")

__all__ = ["BAD_INPUT_EXIT", "build_parser", "main"]

if __name__ == "__main__":
    sys.exit(main())
