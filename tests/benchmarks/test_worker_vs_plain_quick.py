"""`benchmarks/worker_vs_plain.py --quick` prints one well-formed JSON line whose interval brackets its ratio."""

import re

import pytest

from tests.benchmark_runs import run_quick


def test_quick_worker_vs_plain_alternates_the_a3c_worker_and_the_plain_loop():
    out, records = run_quick("worker_vs_plain.py", timeout=300)
    (record,) = records
    assert record["benchmark"] == "worker_vs_plain_loop"
    config = record["config"]
    assert (config["environment"], config["algorithm"], config["envs_per_worker"]) == ("cartpole", "A3C", 1)
    assert config["blocks"] == 2 and config["torch_threads"] == 1
    figures = record["figures"]
    assert figures["worker_cpu_ms_per_env_step"] > 0 and figures["plain_loop_cpu_ms_per_env_step"] > 0
    # With two blocks the median ratio is their mean, each block's own ratio; the interval brackets it.
    assert figures["worker_over_plain_loop_ci_low"] <= figures["worker_over_plain_loop"]
    assert figures["worker_over_plain_loop"] <= figures["worker_over_plain_loop_ci_high"]
    assert figures["worker_over_plain_loop"] == pytest.approx(
        figures["worker_cpu_ms_per_env_step"] / figures["plain_loop_cpu_ms_per_env_step"], rel=0.5
    )
    assert re.match(r"^[0-9a-f]{40}(\+dirty)?$", record["commit"])
    assert "95% interval" in out
