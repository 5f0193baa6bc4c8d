"""What every `rl-tp` command shares: one-line errors, exit statuses, options, absolute paths and printable commands.

Exit statuses: 0 success, 1 a run that failed or was interrupted, 2 bad input
(a wrong argument, a path that is not what the command needs, a missing extra).
Every error a user can cause is one line, `error: WHERE: what is wrong`.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from collections.abc import Callable
from pathlib import Path

OK = 0
FAILED = 1
BAD_INPUT = 2


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line and exit status 2."""

    def __init__(self, *args, allowed_hint: bool = False, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._allowed_hint = allowed_hint

    def error(self, message: str) -> None:
        hint = f"; allowed: see `{self.prog} --help`" if self._allowed_hint else ""
        self.exit(BAD_INPUT, f"error: {self.prog}: {message}{hint}\n")


def positive_int(text: str) -> int:
    """An argparse `type`: an integer >= 1 (`must be >= 1, got 0` otherwise)."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def non_negative_int(text: str) -> int:
    """An argparse `type`: an integer >= 0 (`must be >= 0, got -1` otherwise), for counts where 0 skips a step."""
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def add_calibration_episodes(parser: argparse.ArgumentParser, default: int, what: str) -> None:
    """The `--calibration-episodes` of every command that plots the TP head's calibration (`rl-tp analyze`,
    benchmarks/learning.py and study_archive.py): `what` they count, >= 0 (0 skips the calibration); the help
    ends in its default."""
    parser.add_argument(
        "--calibration-episodes",
        type=non_negative_int,
        default=default,
        help=f"{what} (default {default}; 0 skips the calibration)",
    )


def add_resamples_and_seed(
    parser: argparse.ArgumentParser, resamples: int, resamples_help: str, seed_help: str
) -> None:
    """The `--resamples` (bootstrap resamples, >= 1, default `resamples`) and `--seed` (default 0) of the commands
    that bootstrap their statistics; each help ends in its default."""
    parser.add_argument(
        "--resamples", type=positive_int, default=resamples, help=f"{resamples_help} (default {resamples})"
    )
    parser.add_argument("--seed", type=int, default=0, help=f"{seed_help} (default 0)")


def absolute(path: str | Path) -> Path:
    """`path` made absolute against the current directory (`~` expanded), symlinks kept.

    RLlib hands checkpoint paths to pyarrow, which refuses relative ones
    ("URI has empty scheme"), so every path a user passes goes through here.
    """
    return Path(os.path.abspath(os.path.expanduser(str(path))))


def shell_path(path: str | Path) -> str:
    """`path` as a user would type it here: relative to the current directory when inside it, quoted."""
    text = str(path)
    if "://" in text:
        return shlex.quote(text)
    full = absolute(text)
    try:
        text = str(full.relative_to(Path.cwd()))
    except ValueError:
        text = str(full)
    return shlex.quote(text)


def command_prefix() -> str:
    """How to call `rl-tp` in a fresh shell in the current directory (no activated virtualenv needed)."""
    script = Path(sys.executable).parent / "rl-tp"
    if script.exists():
        return shell_path(script)
    return f"{shlex.quote(sys.executable)} -m rl_tp.cli"


def make_hint(target: str, study: str | Path) -> str | None:
    """`make TARGET STUDY=...` when the current directory is an rl-tp checkout with that target, else None."""
    makefile = Path.cwd() / "Makefile"
    try:
        if f"\n{target}:" not in "\n" + makefile.read_text():
            return None
    except OSError:
        return None
    return f"make {target} STUDY={shell_path(study)}"


def guarded(run: Callable[[], int]) -> int:
    """Run a command; turn the errors a user can cause into one line on stderr and exit status 2."""
    from rl_tp._extras import MissingExtra

    errors = [MissingExtra]
    try:
        from rl_tp.analysis.errors import AnalysisError
        from rl_tp.study.errors import StudyError

        errors += [AnalysisError, StudyError]
    except ImportError:  # pragma: no cover - both ship with the package
        pass
    try:
        return run()
    except tuple(errors) as error:
        print(error.one_line(), file=sys.stderr)
        return BAD_INPUT
