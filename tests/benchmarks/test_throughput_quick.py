"""`benchmarks/throughput.py --quick` prints well-formed JSON with positive figures (no timing thresholds)."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.timescale import scaled

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "throughput.py"
HEAD = subprocess.run(
    ["git", "-C", str(SCRIPT.parent), "rev-parse", "HEAD"], capture_output=True, text=True
).stdout.strip()
COMMIT = re.compile(rf"^{HEAD}(\+dirty)?$")
"""The measured code: this checkout's commit, `+dirty` while its files differ from it."""
TRAINING_FIGURES = {
    "env_steps_per_s_tp_off",
    "env_steps_per_s_tp_on",
    "tp_overhead_ratio",
    "fraction_of_random_action_sampler_tp_off",
    "fraction_of_random_action_sampler_tp_on",
    "learner_peak_rss_mb_tp_off",
    "learner_peak_rss_mb_tp_on",
    "env_runner_peak_rss_mb_tp_off",
    "env_runner_peak_rss_mb_tp_on",
    "learner_memory_ratio",
    "env_runner_memory_ratio",
    "fraction_of_compute_ceiling_tp_off",
    "fraction_of_compute_ceiling_tp_on",
    "fraction_of_plain_loop_tp_off",
    "fraction_of_plain_loop_tp_on",
    "ratio_to_sb3_a2c_tp_on",
}


def test_quick_throughput_benchmark_prints_complete_json():
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick"], capture_output=True, text=True, timeout=scaled(600), check=True
    ).stdout
    records = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    by_name = {}
    for record in records:
        assert set(record) == {"benchmark", "config", "figures", "machine", "versions", "commit"}
        assert COMMIT.match(record["commit"]), record["commit"]
        assert record["machine"]["cores"] > 0 and record["machine"]["cpu"]
        assert {"python", "ray", "torch"} <= set(record["versions"])
        # Every figure is positive, except the cores left idle and the CPU share stolen, which can be none.
        assert all(value > 0 for key, value in record["figures"].items() if not re.search("idle|steal", key)), record
        assert all(value >= 0 for value in record["figures"].values()), record
        by_name.setdefault(record["benchmark"], []).append(record)
    assert [r["config"]["environment"] for r in by_name["random_action_sampler"]] == ["cartpole"]
    assert "ceiling" not in by_name  # the random-action rate is not called a ceiling any more
    # The yardsticks measured in the same run: the network's plain-PyTorch ceiling and SB3's A2C, K = 1.
    (compute,) = by_name["compute_ceiling"]
    assert {key: compute["config"][key] for key in ("environment", "envs_per_worker", "beside", "repeats")} == {
        "environment": "cartpole",
        "envs_per_worker": 1,
        "beside": "A3C",
        "repeats": 1,
    }
    ceiling_figures = {"inference_samples_per_s", "learn_samples_per_s", "env_steps_per_s"}
    assert ceiling_figures | {"env_only_steps_per_s", "plain_loop_steps_per_s"} <= set(compute["figures"])
    (sb3,) = by_name["sb3_a2c"]
    assert sb3["config"] == {"environment": "cartpole", "envs": 1, "torch_threads": 1}
    (training,) = by_name["training_throughput"]
    assert training["config"]["algorithm"] == "A3C"
    assert TRAINING_FIGURES <= set(training["figures"])
    # One round: each fraction is that round's training run over the ceiling measured beside it.
    figures, ceiling = training["figures"], compute["figures"]
    for side in ("tp_off", "tp_on"):
        rate = figures[f"env_steps_per_s_{side}"]
        assert figures[f"fraction_of_compute_ceiling_{side}"] == pytest.approx(rate / ceiling["env_steps_per_s"])
        assert figures[f"fraction_of_plain_loop_{side}"] == pytest.approx(rate / ceiling["plain_loop_steps_per_s"])
    # Where the time goes: cores busy in the learner's process and the EnvRunners, and A3C's own split.
    breakdown = {
        "learner_process_cpu_cores",
        "env_runners_cpu_cores",
        "idle_or_other_cores",
        "a3c_worker_sample_s",
        "a3c_worker_gradient_s",
    }
    assert {f"time_{key}_tp_on" for key in breakdown} <= set(training["figures"])
    assert training["figures"]["time_idle_or_other_cores_tp_on"] <= training["machine"]["cores"]
    if Path("/proc/stat").is_file():  # What the hypervisor took while each side ran, a share of all CPU time.
        steal = {key: training["figures"][key] for key in ("cpu_steal_share_tp_off", "cpu_steal_share_tp_on")}
        assert all(0 <= value <= 1 for value in steal.values()), steal
        assert 0 <= compute["figures"]["cpu_steal_share"] <= 1
    assert "on/off" in out  # The human-readable table follows the JSON.


def test_quick_comparison_with_a_baseline_checkout_runs_both_sides(tmp_path):
    # The baseline here is this checkout itself: the plumbing is what is tested, not a speed-up.
    root = SCRIPT.parents[1]
    run = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", "--baseline", str(root)],
        capture_output=True,
        text=True,
        timeout=scaled(600),
        check=True,
    )
    (record,) = [json.loads(line) for line in run.stdout.splitlines() if line.startswith("{")]
    assert record["benchmark"] == "throughput_vs_baseline"
    assert record["config"]["baseline"] == str(root) and record["config"]["algorithm"] == "A3C"
    # Both sides' code is named: here the baseline is this very checkout.
    assert COMMIT.match(record["commit"]) and COMMIT.match(record["config"]["baseline_commit"]), record
    figures = record["figures"]
    assert figures["env_steps_per_s_here"] > 0 and figures["env_steps_per_s_baseline"] > 0
    assert figures["ratio_to_baseline"] == figures["env_steps_per_s_here"] / figures["env_steps_per_s_baseline"]
    assert "baseline/s" in run.stdout

    missing = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", "--baseline", str(tmp_path)], capture_output=True, text=True
    )
    assert missing.returncode != 0
    assert (
        missing.stderr.strip()
        == f"throughput.py: --baseline {tmp_path}: not an rl-tp checkout (no benchmarks/throughput.py)"
    )
