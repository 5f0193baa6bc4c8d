"""`rl-tp analyze STUDY_DIR` (also `python -m rl_tp.analyze`): the paper's figures and an honest summary of a study.

Writes `learning_curves.png`, `tp_diagnostics.png` (with the calibration
panel when a TP trial has a checkpoint), `lambda_sensitivity.png` (for a
lambda_TP sweep), `aggregate.png` (five or more environments), `summary.md`
and `summary.csv` to `--out` (default `STUDY_DIR/analysis`). Works on a study
that is still running. Everything is written into a temporary folder first and
moved into `--out` only when all of it succeeded, so a failure leaves `--out`
as it was. Bad input is one line, `error: PATH: problem`, and exit status 2.
What could not be read (a running trial's missing files; a damaged file's
rows, counted per trial) is one `note:` line each on stderr.

`--window`, `--threshold` and `--win-rate-target` default to the study file's
`report:` keys (recorded in every trial's `params.json`), which
`benchmarks/learning.py` reads too, so both score a study alike.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from pathlib import Path

from rl_tp.cli.common import (
    OK,
    OneLineParser,
    absolute,
    add_calibration_episodes,
    add_resamples_and_seed,
    guarded,
    positive_int,
)

PROG = "rl-tp analyze"


def _win_rate(text: str) -> float:
    value = float(text)
    if not 0 < value <= 1:
        raise argparse.ArgumentTypeError(f"must be in (0, 1], got {value:g}")
    return value


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    from rl_tp.analysis.defaults import BOOTSTRAP_RESAMPLES, CALIBRATION_EPISODES, DEFAULT_WINDOW

    parser = OneLineParser(prog=prog, description="Figures and summary statistics of a TP study folder.")
    parser.add_argument("study_dir", type=Path, help="the study folder, <storage>/<name>/ (as printed by `rl-tp tune`)")
    parser.add_argument("--out", type=Path, help="output folder (default: STUDY_DIR/analysis)")
    parser.add_argument(
        "--window",
        type=positive_int,
        help=(
            f"moving-average window in episodes (default: the study file's report.window, else {DEFAULT_WINDOW}; "
            "the paper: 100 lambda study, 5000 Pommerman)"
        ),
    )
    parser.add_argument(
        "--threshold",
        type=float,
        help="return threshold for 'steps to threshold' (default: the study file's report.threshold, "
        "else per setting the baseline's mean final return)",
    )
    parser.add_argument(
        "--win-rate-target",
        type=_win_rate,
        help="a win rate in (0, 1] whose first crossing is scored besides 50%% and 80%% "
        "(default: the study file's report.win_rate_target)",
    )
    add_calibration_episodes(
        parser,
        CALIBRATION_EPISODES,
        "episodes each TP seed's final checkpoint plays for the calibration plot, pooled per coefficient",
    )
    add_resamples_and_seed(
        parser, BOOTSTRAP_RESAMPLES, "bootstrap resamples", "seed of the bootstrap and the roll-outs"
    )
    return parser


def write_atomically(out: Path, write) -> list[Path]:
    """Call `write(tmp_dir)` -> files written there; on success move them into `out`, else leave `out` alone."""
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    try:
        written = write(staging)
        out.mkdir(parents=True, exist_ok=True)
        moved = []
        for path in written:
            target = out / path.relative_to(staging)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(path, target)
            moved.append(target)
        return moved
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def main(argv: list[str] | None = None, prog: str = PROG) -> int:
    args = build_parser(prog).parse_args(argv)

    def run() -> int:
        from rl_tp._extras import require

        require("analysis")
        from rl_tp.analysis.defaults import DEFAULT_WINDOW
        from rl_tp.analysis.study import finished_only, load_results

        study_dir = absolute(args.study_dir)
        out = absolute(args.out) if args.out else study_dir / "analysis"
        study = finished_only(load_results(study_dir))  # a trial still running has no final result yet
        # The figures and the calibration's roll-outs import matplotlib, torch and RLlib: only once
        # there is a study to report, so that a wrong path is answered at once.
        from rl_tp.analysis.report import write_report
        from rl_tp.analysis.summary import SUMMARY_MD

        window = args.window or study.reporting.window or DEFAULT_WINDOW
        reports = []

        def write(staging: Path) -> list[Path]:
            report = write_report(
                study,
                staging,
                window,
                args.threshold,
                args.calibration_episodes,
                args.resamples,
                args.seed,
                args.win_rate_target,
            )
            reports.append(report)
            return report.files

        files = write_atomically(out, write)
        report = reports[0]
        print(out.joinpath(SUMMARY_MD).read_text())
        for note in report.notes + study.problems:
            print(f"note: {note}", file=sys.stderr)
        for path in files:
            print(f"wrote {path}")
        return OK

    return guarded(run)
