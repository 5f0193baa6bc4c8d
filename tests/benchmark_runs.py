"""A benchmark script's `--quick` mode as the suite runs it: a subprocess, then its JSON lines."""

import json
import subprocess
import sys
from pathlib import Path

from tests.timescale import scaled

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def run_quick(script: str, *args: str, timeout: float) -> tuple[str, list[dict]]:
    """Run `benchmarks/<script> --quick *args` with this Python; return its stdout and its records.

    The records are the lines that start with `{` (each benchmark prints one JSON line per
    measurement, then a human table); a non-zero exit raises CalledProcessError. `timeout` is in
    idle-machine seconds (scaled by the suite's time factor, `tests/timescale.py`).
    """
    out = subprocess.run(
        [sys.executable, str(BENCHMARKS / script), "--quick", *args],
        capture_output=True,
        text=True,
        timeout=scaled(timeout),
        check=True,
    ).stdout
    return out, [json.loads(line) for line in out.splitlines() if line.startswith("{")]
