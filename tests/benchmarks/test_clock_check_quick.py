"""`benchmarks/clock_check.py --quick`: A3C-TP's head learns i/N on the clock env, feed-forward and recurrent."""

from tests.benchmark_runs import run_quick


def test_the_tp_head_learns_the_clock_through_a_feedforward_and_a_recurrent_trunk():
    _, records = run_quick("clock_check.py", timeout=300)
    rows = {record["config"]["row"]: record for record in records}
    assert set(rows) == {"ff", "lstm_no_value_loss"}
    for record in rows.values():
        assert record["benchmark"] == "clock_check" and record["figures"]["env_steps"] >= 600 * 4 * 20
    # Scored on fresh episodes, the state carried step by step. A head whose predictions and
    # targets do not meet (or that gets no gradient) scores about 0: it was 0.72 and 0.98 here.
    assert rows["ff"]["figures"]["corr"] > 0.5
    recurrent = rows["lstm_no_value_loss"]["figures"]
    assert recurrent["corr"] > 0.9 and recurrent["r2"] > 0.3
    # The trunk still carries the clock: a linear probe of its features reads it.
    assert min(r["figures"]["probe_r2"] for r in rows.values()) > 0.9
