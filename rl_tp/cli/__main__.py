"""`python -m rl_tp.cli COMMAND ...`: the `rl-tp` console script without the script."""

import sys

from rl_tp.cli import main

sys.exit(main())
