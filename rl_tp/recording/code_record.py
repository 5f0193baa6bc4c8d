"""`code.json` in a study folder: which code ran its trials, with which loss, with lambda_TP in which units.

A learning result is only comparable with another when both were made by the same loss
(A3C's `loss_reduction` changed the weight of TP 20-fold) and the same code. The trials'
own files do not say so; the runner writes this record when a study starts and adds one
entry per resume, so a study folder copied elsewhere still says what made it, and
`rl_tp.analysis.load_results` and `benchmarks/learning.py` carry it into every report.
"""

from __future__ import annotations

import json
import os
import subprocess
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

CODE_FILE = "code.json"

TP_COEFF_UNITS = "lambda_TP in the paper's units (rl_tp.tp.units)"
"""What a study's `tp.coeff` means since rl_tp.tp.units: the same number is the same balance on every learner."""


def checkout_commit(path: Path, exclude: tuple[str, ...] = ()) -> str:
    """The commit of the git checkout holding `path`, `+dirty` if its code differs from it.

    Dirty means a tracked file changed or an untracked file that git does not ignore exists,
    outside the `exclude` folders (paths relative to the checkout's root). Outside a git
    checkout (rl_tp installed from a wheel) the answer says so instead of a hash.
    """
    folder = path if path.is_dir() else path.parent

    def git(where: Path, *args: str) -> str:
        return subprocess.run(
            ["git", "-C", str(where), *args], capture_output=True, text=True, check=True
        ).stdout.strip()

    try:
        root = Path(git(folder, "rev-parse", "--show-toplevel"))
        head = git(root, "rev-parse", "HEAD")
        pathspec = [".", *(f":!{folder_name}" for folder_name in exclude)]
        changes = git(root, "status", "--porcelain", "--untracked-files=all", "--", *pathspec)
    except (OSError, subprocess.CalledProcessError):
        return f"unknown (not in a git checkout: {folder})"
    return f"{head}+dirty" if changes else head


RESULTS_FOLDER = "benchmarks/results"
"""Where measured results are saved: a new file there does not make the code that measured it dirty."""


def rl_tp_commit() -> str:
    """The commit of the `rl_tp` package this process imported (its checkout, which `PYTHONPATH` may name).

    Results being written under `benchmarks/results/` (an evaluation's or a probe's JSON) do not count as a change.
    """
    return checkout_commit(Path(__file__).resolve().parents[1], exclude=(RESULTS_FOLDER,))


def record_code(
    study_dir: Path, algorithm: str, loss_reduction: Any, resumed: bool, overrides: list[str] | None = None
) -> dict[str, Any]:
    """Write (or, on a resume, extend) STUDY/code.json; returns what it now holds.

    `loss_reduction` is A3C's (the study's own value, else the code's default); other
    algorithms' RLlib losses are means over the batch. Each run, first and resumed, adds
    `{"commit", "started", "resumed", "overrides"}` to `runs`: a study resumed by other code
    says so, and the first run's `--set` overrides are what a resume must repeat
    (`started_overrides`).
    """
    path = Path(study_dir) / CODE_FILE
    record: dict[str, Any] = {}
    if resumed and path.exists():
        try:
            record = json.loads(path.read_text())
        except ValueError:
            record = {"note": f"the earlier {CODE_FILE} was unreadable and is replaced"}
    record.setdefault("algorithm", algorithm)
    record.setdefault("loss_reduction", loss_reduction)
    record.setdefault("tp_coeff_units", TP_COEFF_UNITS)
    started = datetime.now(timezone.utc).isoformat(timespec="seconds")
    run = {"commit": rl_tp_commit(), "started": started, "resumed": resumed, "overrides": list(overrides or [])}
    record.setdefault("runs", []).append(run)
    path.parent.mkdir(parents=True, exist_ok=True)
    scratch = path.with_suffix(".json.tmp")
    scratch.write_text(json.dumps(record, indent=1) + "\n")
    os.replace(scratch, path)
    return record


def started_overrides(record: dict[str, Any]) -> list[str] | None:
    """The `--set` overrides the study's first run was started with; None where code.json does not say
    (a study written before session 28 recorded them)."""
    runs = record.get("runs") or []
    first = runs[0] if runs and isinstance(runs[0], dict) else {}
    overrides = first.get("overrides")
    return list(overrides) if isinstance(overrides, list) else None


def read_code_record(study_dir: Path) -> dict[str, Any]:
    """STUDY/code.json as a dict; `{}` for a study run before rl-tp wrote it (or an unreadable one)."""
    try:
        record = json.loads((Path(study_dir) / CODE_FILE).read_text())
    except (OSError, ValueError):
        return {}
    return record if isinstance(record, dict) else {}
