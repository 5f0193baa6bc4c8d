"""`rl-tp tune STUDY.yaml` (also `python -m rl_tp.tune`): run a whole TP study with Ray Tune.

Bad input is answered with one line, `error: FILE: KEY (line N): message;
allowed: ...`, and exit status 2, before Ray is started. At the end the run
prints the exact command that analyses the study (or resumes it), runnable as
printed in a fresh shell in the same directory.
"""

from __future__ import annotations

import argparse

from rl_tp.cli.common import OneLineParser, guarded

PROG = "rl-tp tune"


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog=prog, allowed_hint=True, description="Run a Terminal Prediction study described by a YAML file."
    )
    parser.add_argument("config", help="study YAML file (see tune_configs/)")
    parser.add_argument(
        "--dry-run", action="store_true", help="validate, list the trials and exit without starting Ray"
    )
    parser.add_argument("--resume", action="store_true", help="continue an interrupted study from its last checkpoints")
    parser.add_argument("--address", help="join this Ray cluster (default: RAY_ADDRESS, else start a local Ray)")
    parser.add_argument("--storage-path", help="where study folders go: a shared path or URI (default: ./results)")
    parser.add_argument("--name", help="study folder name (default: the file's `name`, else its stem)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a study key, e.g. --set tp.coeff=0.75 (repeatable)",
    )
    parser.add_argument(
        "--dashboard-host", default="127.0.0.1", help="interface for a local Ray's dashboard (default 127.0.0.1 only)"
    )
    parser.add_argument(
        "--no-dashboard",
        dest="dashboard",
        action="store_false",
        help="start a local Ray without its dashboard (fewer processes: for CI and shared machines)",
    )
    return parser


def main(argv: list[str] | None = None, prog: str = PROG) -> int:
    args = build_parser(prog).parse_args(argv)

    def run() -> int:
        from rl_tp.cli.runner import RunOptions, main_with_options

        options = RunOptions(
            overrides=args.overrides,
            dry_run=args.dry_run,
            resume=args.resume,
            address=args.address,
            storage_path=args.storage_path,
            name=args.name,
            dashboard_host=args.dashboard_host,
            dashboard=args.dashboard,
        )
        return main_with_options(args.config, options)

    return guarded(run)
