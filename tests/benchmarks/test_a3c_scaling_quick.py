"""`benchmarks/a3c_scaling.py --quick` prints well-formed JSON with positive figures (no timing thresholds)."""

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "a3c_scaling.py"


def test_quick_a3c_scaling_prints_one_line_per_worker_count():
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick"], capture_output=True, text=True, timeout=300, check=True
    ).stdout
    records = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    assert [r["config"]["workers"] for r in records] == [1, 2]
    for record in records:
        assert record["benchmark"] == "a3c_scaling"
        assert set(record["figures"]) == {"env_steps_per_s", "updates_per_s", "worker_sample_s", "worker_gradient_s"}
        assert all(value > 0 for value in record["figures"].values())
        assert record["machine"]["cores"] > 0 and {"python", "ray", "torch"} <= set(record["versions"])
    assert "updates/s" in out
