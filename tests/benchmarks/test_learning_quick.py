"""`benchmarks/learning.py --quick` runs a real 2-seed A3C vs A3C-TP study and prints complete JSON."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.timescale import scaled

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "learning.py"
FIGURES = {
    "steps_to_threshold_mean", "steps_to_threshold_ci_low", "steps_to_threshold_ci_high",
    "auc_mean", "auc_ci_low", "auc_ci_high", "final_return_mean",
    "auc_diff", "auc_diff_ci_low", "auc_diff_ci_high", "auc_p_value",
}  # fmt: skip


def test_quick_learning_benchmark_prints_one_record_per_tp_coefficient(tmp_path):
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", "--storage-path", str(tmp_path)],
        capture_output=True, text=True, timeout=scaled(600), check=True,
    ).stdout  # fmt: skip
    records = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    assert [(r["config"]["task"], r["config"]["tp_coeff"]) for r in records] == [("cartpole", 0.0), ("cartpole", 0.5)]
    for record in records:
        assert set(record) == {"benchmark", "config", "figures", "machine", "versions", "commit"}
        assert re.match(r"^[0-9a-f]{40}(\+dirty)?$", record["commit"]), record["commit"]
        assert record["benchmark"] == "learning_efficiency"
        assert record["config"]["seeds"] == 2 and record["config"]["env_steps_per_trial"] == 1_500
        assert set(record["figures"]) == FIGURES
        f = record["figures"]
        # CartPole pays +1 per step, so every return and the area under the curve are positive.
        assert 0 < f["auc_ci_low"] <= f["auc_mean"] <= f["auc_ci_high"]
        assert f["final_return_mean"] > 0
        reached, seeds = record["config"]["reached_threshold"].split("/")
        assert int(seeds) == 2 and 0 <= int(reached) <= 2
        # Steps to threshold is a number exactly when some seed reached it.
        assert (f["steps_to_threshold_mean"] is None) == (reached == "0")
    baseline, tp = (r["figures"] for r in records)
    assert baseline["auc_diff"] is None and baseline["auc_p_value"] is None  # The baseline is the reference.
    assert tp["auc_diff"] == pytest.approx(tp["auc_mean"] - baseline["auc_mean"])
    assert tp["auc_diff_ci_low"] <= tp["auc_diff"] <= tp["auc_diff_ci_high"]
    assert 0.0 <= tp["auc_p_value"] <= 1.0
    # The study stays where it was asked to be, readable by the analysis library.
    assert len(list(tmp_path.glob("learning-cartpole-*/*/result.json"))) == 4
