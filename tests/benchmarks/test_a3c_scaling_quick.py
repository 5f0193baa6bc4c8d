"""`benchmarks/a3c_scaling.py --quick` prints well-formed JSON with positive figures (no timing thresholds)."""

import re

from tests.benchmark_runs import run_quick


def test_quick_a3c_scaling_prints_one_line_per_worker_count():
    out, records = run_quick("a3c_scaling.py", timeout=300)
    assert [r["config"]["workers"] for r in records] == [1, 2]
    for record in records:
        assert record["benchmark"] == "a3c_scaling"
        assert set(record["figures"]) == {"env_steps_per_s", "updates_per_s", "worker_sample_s", "worker_gradient_s"}
        assert all(value > 0 for value in record["figures"].values())
        assert record["machine"]["cores"] > 0 and {"python", "ray", "torch"} <= set(record["versions"])
        assert re.match(r"^[0-9a-f]{40}(\+dirty)?$", record["commit"]) and "label" not in record
    assert "updates/s" in out
