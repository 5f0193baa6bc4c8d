"""`python -m rl_tp.analyze STUDY_DIR`: the paper's figures and an honest summary of a study.

Writes `learning_curves.png`, `tp_diagnostics.png` (with the calibration
panel when a TP trial has a checkpoint), `lambda_sensitivity.png` (for a
lambda_TP sweep), `aggregate.png` (five or more environments), `summary.md`
and `summary.csv` to `--out` (default `STUDY_DIR/analysis`). Works on a study
that is still running. Bad input is one line, `error: PATH: problem`, and
exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import List, Optional

from rl_tp.analysis.errors import AnalysisError
from rl_tp.analysis.report import CALIBRATION_EPISODES, DEFAULT_WINDOW, write_report
from rl_tp.analysis.stats import BOOTSTRAP_RESAMPLES
from rl_tp.analysis.study import load_study
from rl_tp.analysis.summary import SUMMARY_MD

BAD_INPUT_EXIT = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # One line and status 2, like every other bad input.
        self.exit(BAD_INPUT_EXIT, f"error: {self.prog}: {message}\n")


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m rl_tp.analyze", description="Figures and summary statistics of a TP study folder.")
    parser.add_argument("study_dir", type=Path, help="the study folder, <storage>/<name>/ (as printed by rl_tp.tune)")
    parser.add_argument("--out", type=Path, help="output folder (default: STUDY_DIR/analysis)")
    parser.add_argument("--window", type=_positive, default=DEFAULT_WINDOW,
                        help=f"moving-average window in episodes (default {DEFAULT_WINDOW}; the paper: 100 lambda study, 5000 Pommerman)")
    parser.add_argument("--threshold", type=float, help="return threshold for 'steps to threshold' (default: per setting, the baseline's mean final return)")
    parser.add_argument("--calibration-episodes", type=int, default=CALIBRATION_EPISODES,
                        help=f"episodes rolled out per setting for the calibration plot (default {CALIBRATION_EPISODES}; 0 skips it)")
    parser.add_argument("--resamples", type=_positive, default=BOOTSTRAP_RESAMPLES, help=f"bootstrap resamples (default {BOOTSTRAP_RESAMPLES})")
    parser.add_argument("--seed", type=int, default=0, help="seed of the bootstrap and the roll-outs (default 0)")
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        study = load_study(args.study_dir)
        report = write_report(study, args.out or args.study_dir / "analysis", args.window, args.threshold,
                              args.calibration_episodes, args.resamples, args.seed)
    except AnalysisError as error:
        print(error.one_line(), file=sys.stderr)
        return BAD_INPUT_EXIT
    print(report.out.joinpath(SUMMARY_MD).read_text())
    for note in report.notes + study.problems:
        print(f"note: {note}", file=sys.stderr)
    for path in report.files:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
