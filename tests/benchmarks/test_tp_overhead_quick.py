"""`benchmarks/tp_overhead.py --quick` prints one well-formed JSON line whose interval brackets its ratio."""

import re

from tests.benchmark_runs import run_quick


def test_quick_tp_overhead_alternates_tp_off_and_on_on_one_worker():
    out, records = run_quick("tp_overhead.py", "--label", "a comparison row", timeout=300)
    (record,) = records
    assert record["benchmark"] == "tp_overhead_worker"
    assert record["config"]["environment"] == "cartpole" and record["config"]["algorithm"] == "A3C"
    assert record["config"]["blocks"] == 2 and record["config"]["torch_threads"] == 1
    figures = record["figures"]
    assert figures["env_steps_per_s_tp_off"] > 0 and figures["env_steps_per_s_tp_on"] > 0
    # The ratio is the median of the blocks' ratios; the interval brackets it.
    assert figures["tp_overhead_ratio_ci_low"] <= figures["tp_overhead_ratio"] <= figures["tp_overhead_ratio_ci_high"]
    assert record["machine"]["cores"] > 0 and {"python", "ray", "torch"} <= set(record["versions"])
    # What code made the row, and what the run was called (`--label`).
    assert re.match(r"^[0-9a-f]{40}(\+dirty)?$", record["commit"]) and record["label"] == "a comparison row"
    assert "95% interval" in out
