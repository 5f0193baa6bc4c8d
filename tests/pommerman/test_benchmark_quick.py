"""The speed benchmark's --quick mode prints well-formed JSON (no timing thresholds)."""

from tests.benchmark_runs import run_quick


def test_quick_benchmark_prints_complete_json_lines():
    out, records = run_quick("pommerman_speed.py", timeout=120)
    assert {(r["benchmark"], r["config"].get("opponent")) for r in records} == {
        ("env_step", "static"),
        ("env_step", "random"),
        ("env_step", "rule_based"),
        ("env_reset", None),
    }
    for r in records:
        assert set(r) == {"benchmark", "commit", "config", "figures", "machine", "versions"}
        assert r["figures"] and all(v > 0 for v in r["figures"].values())
        assert r["machine"]["cpu"] and r["machine"]["cores"] > 0
        assert set(r["versions"]) == {"python", "numpy", "numba"}
    assert "steps_per_s" in out and "reset_ms" in out  # the human table follows
