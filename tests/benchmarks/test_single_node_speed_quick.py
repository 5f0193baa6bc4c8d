"""`benchmarks/single_node_speed.py --quick`: both A3C update paths beside SB3, as JSON (no timing thresholds)."""

import pytest

from tests.benchmark_runs import run_quick


def test_quick_single_node_speed_prints_both_paths_beside_their_yardstick():
    out, records = run_quick("single_node_speed.py", timeout=300)
    (record,) = records
    assert record["benchmark"] == "single_node_speed"
    config, figures = record["config"], record["figures"]
    assert config["row"] == "cartpole_k8" and config["yardstick"] == "sb3_a2c" and config["target"] == 1.0
    for side in ("hogwild", "central"):
        assert figures[f"env_steps_per_s_{side}"] > 0
        assert 0 <= figures[f"idle_share_{side}"] < 1
        # The ratio is the run over the yardstick measured beside it, round by round.
        (ratio,) = figures[f"ratios_{side}"]
        assert ratio == figures[f"ratio_to_sb3_a2c_{side}"]
        assert ratio * figures["sb3_a2c_steps_per_s"] == pytest.approx(figures[f"env_steps_per_s_{side}"])
    assert figures["target_met"] == (figures["ratio_to_sb3_a2c_hogwild"] >= 1.0)
    assert figures["idle_target_met"] == (figures["idle_share_hogwild"] <= 0.10)
    assert "cartpole_k8" in out.splitlines()[-1]  # the table's row
