"""`rl-tp bench [--quick] [--only NAME ...]`: run the benchmark scripts of a checkout, as `make bench` does.

The scripts live in the checkout's `benchmarks/` folder (they are not part of
the installed package); each runs in its own process, one after the other,
and the command stops at the first that fails. The full suite takes about two
hours on a 2-core machine; `--quick` runs each script's short CI mode.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from rl_tp.cli.common import BAD_INPUT, FAILED, OK, OneLineParser, guarded

PROG = "rl-tp bench"
BENCHMARKS = ("pommerman_speed", "a3c_scaling", "tp_overhead", "worker_vs_plain", "throughput", "learning")
"""In the order `make bench` runs them (the cheap ones first)."""


def benchmarks_dir() -> Path | None:
    """`benchmarks/` of the checkout rl_tp is installed from (editable), else of the current directory."""
    for root in (Path(__file__).resolve().parents[2], Path.cwd()):
        if (root / "benchmarks" / f"{BENCHMARKS[0]}.py").exists():
            return root / "benchmarks"
    return None


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    parser = OneLineParser(prog=prog, description="Run the benchmark scripts (benchmarks/*.py), as `make bench` does.")
    parser.add_argument("--quick", action="store_true", help="each script's short mode (what CI runs)")
    parser.add_argument(
        "--only",
        action="append",
        choices=BENCHMARKS,
        metavar="NAME",
        help=f"run only this script (repeatable; one of {', '.join(BENCHMARKS)})",
    )
    return parser


def main(argv: list[str] | None = None, prog: str = PROG) -> int:
    args = build_parser(prog).parse_args(argv)

    def run() -> int:
        from rl_tp._extras import require

        require("bench")
        folder = benchmarks_dir()
        if folder is None:
            print(
                f"error: {Path.cwd()}: no benchmarks/ folder here; allowed: run `rl-tp bench` in an rl-tp checkout",
                file=sys.stderr,
            )
            return BAD_INPUT
        for name in args.only or BENCHMARKS:
            command = [sys.executable, str(folder / f"{name}.py")] + (["--quick"] if args.quick else [])
            print(f"== {name}: {' '.join(command[1:])}", flush=True)
            status = subprocess.run(command, cwd=folder.parent).returncode
            if status != 0:
                print(f"error: benchmarks/{name}.py: exited with status {status}", file=sys.stderr)
                return FAILED
        return OK

    return guarded(run)
