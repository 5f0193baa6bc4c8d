"""`rl-tp COMMAND ...`: one command line for running, analysing, evaluating and benchmarking TP studies.

Each command is its own module (`rl_tp.cli.tune`, `.analyze`, `.evaluate`,
`.probe`, `.bench`), imported only when it runs, so `rl-tp --help` starts no Ray and
loads no torch; `common` is what they share. `runner` is the body of `tune`:
it runs (or dry-runs, or resumes) a study with Ray Tune, handing it the
recording callbacks, and prints the summary; `dashboard` starts or joins Ray
and says how to reach the dashboard. `python -m rl_tp.tune`, `python -m
rl_tp.analyze` and `python -m rl_tp.evaluate` are the same commands.

The commands are the top of the package: nothing but those three
`python -m` entry points imports them.

May import: `rl_tp.study`, `rl_tp.recording`, `rl_tp.analysis`, `rl_tp._quiet`
and the foundation modules.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable

from rl_tp.cli.common import BAD_INPUT, OK

COMMANDS = {
    "tune": ("CONFIG", "run (or --dry-run, or --resume) the study a YAML file describes, with Ray Tune"),
    "analyze": ("STUDY", "figures and the summary table (intervals, verdict) of a study folder"),
    "evaluate": ("PATH", "play a checkpoint, or a trial's or a study's latest checkpoint, and show its TP head"),
    "probe": ("PATH", "is the TP target readable under a checkpoint's policy: online head, linear probe, fresh net"),
    "bench": ("", "run the benchmark scripts of this checkout (as `make bench`)"),
}

HELP = "\n".join(
    [
        "usage: rl-tp COMMAND [ARGS ...]",
        "",
        "Terminal Prediction for Ray RLlib: run, analyse, evaluate and benchmark studies.",
        "",
        "commands:",
    ]
    + [f"  {f'{name} {arg}'.strip():<18}{text}" for name, (arg, text) in COMMANDS.items()]
    + ["", "`rl-tp COMMAND --help` lists a command's options."]
)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(HELP, file=sys.stdout if argv else sys.stderr)
        return OK if argv else BAD_INPUT
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"error: rl-tp: unknown command '{command}'; allowed: {', '.join(COMMANDS)}", file=sys.stderr)
        return BAD_INPUT
    module = importlib.import_module(f"rl_tp.cli.{command}")
    return module.main(rest, prog=f"rl-tp {command}")


def python_m(command: str) -> tuple[Callable, Callable]:
    """`build_parser()` and `main(argv)` of `python -m rl_tp.COMMAND`: the `rl-tp COMMAND` ones under that name.

    `rl_tp/tune.py`, `analyze.py` and `evaluate.py` are only these two, so the
    three spellings of a command cannot drift apart.
    """
    prog = f"python -m rl_tp.{command}"
    module = importlib.import_module(f"rl_tp.cli.{command}")

    def build_parser():
        return module.build_parser(prog)

    def main(argv: list[str] | None = None) -> int:
        return module.main(argv, prog=prog)

    return build_parser, main
