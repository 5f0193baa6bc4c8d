"""`python -m tests.reliability.launch STUDY.yaml ...`: the real `python -m rl_tp.tune`, with the test
envs registered."""

import sys

import tests.reliability.envs  # noqa: F401  (registers the test env ids with gymnasium)
from rl_tp.tune import main

if __name__ == "__main__":
    sys.exit(main())
