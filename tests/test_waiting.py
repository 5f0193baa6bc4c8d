"""The suite's waiting helpers: `train_until` predicates read a key an iteration did not report as "not yet"."""

from tests.waiting import metric, train_until

TP_VALID = "learners/default_policy/tp_valid_fraction"


class _ScriptedAlgo:
    """Returns the given results from `train()`, one per call, as an algorithm would on a loaded machine."""

    def __init__(self, results: list[dict]) -> None:
        self._results = iter(results)

    def train(self) -> dict:
        return next(self._results)


def test_metric_reads_a_tune_path_and_a_missing_key_as_the_default():
    result = {"learners": {"default_policy": {"tp_valid_fraction": 0.25}}, "a3c": {"updates": []}}
    assert metric(result, TP_VALID) == 0.25
    assert metric(result, "a3c/updates") == []
    assert metric({"training_iteration": 1}, TP_VALID) is None
    assert metric({"learners": {}}, TP_VALID, 0) == 0
    assert metric(result, "learners/default_policy/tp_valid_fraction/more", -1) == -1  # Through a number.


def test_train_until_goes_on_past_iterations_that_applied_no_update():
    # The first iteration applied no update (no `learners` key); the next one had no valid TP step yet.
    results = [
        {"training_iteration": 1},
        {"training_iteration": 2, "learners": {"default_policy": {"tp_valid_fraction": float("nan")}}},
        {"training_iteration": 3, "learners": {"default_policy": {"tp_valid_fraction": 0.5}}},
        {"training_iteration": 4, "learners": {"default_policy": {"tp_valid_fraction": 0.5}}},
    ]
    got = train_until(_ScriptedAlgo(results), lambda results: metric(results[-1], TP_VALID, 0) > 0, seconds=60)
    assert [r["training_iteration"] for r in got] == [1, 2, 3]
