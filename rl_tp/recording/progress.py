"""What Tune's live table shows: per trial, env steps, env steps/s, the latest mean return, the share of
its budget done and an ETA.

`BudgetCallback` adds two keys to every result, before the table and the
loggers see it: `budget/done_pct`, the share of the trial's stop budget used
(the largest share over `stop.env_steps`, `stop.wall_time_s` and
`stop.iterations`, since the first one reached ends the trial;
`stop.target_return` is a goal, not a budget), and `budget/eta`, the time
left at the trial's pace so far (`h:mm:ss`; a trial can end sooner when it
reaches `stop.target_return`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from ray.tune import CLIReporter
from ray.tune.callback import Callback

from rl_tp.recording.episodes import THROUGHPUT_KEY

DONE_KEY = "budget/done_pct"
ETA_KEY = "budget/eta"
NOT_A_BUDGET = ("env_runners/episode_return_mean",)
"""Stop keys that are goals rather than budgets (no share of them is 'done')."""

METRIC_COLUMNS = {
    "training_iteration": "iter",
    "env_runners/num_env_steps_sampled_lifetime": "env steps",
    THROUGHPUT_KEY: "env steps/s",
    "env_runners/episode_return_mean": "mean return",
    "time_total_s": "time (s)",
    DONE_KEY: "% done",
    ETA_KEY: "ETA",
}
REPORT_EVERY_S = 30


def _lookup(result: Mapping[str, Any], key: str) -> float | None:
    """`result["a/b"]`, else `result["a"]["b"]`, as a float (None when absent or not a number)."""
    value = result.get(key)
    if value is None:
        value = result
        for part in key.split("/"):
            if not isinstance(value, Mapping) or part not in value:
                return None
            value = value[part]
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


def budget_progress(result: Mapping[str, Any], stop: Mapping[str, float]) -> dict[str, Any]:
    """`{DONE_KEY: percent, ETA_KEY: 'h:mm:ss'}` for one result, `{}` when no budget applies yet."""
    shares = []
    for key, limit in stop.items():
        value = _lookup(result, key)
        if key in NOT_A_BUDGET or value is None or not limit or limit <= 0:
            continue
        shares.append(min(1.0, max(0.0, value / limit)))
    if not shares:
        return {}
    done = max(shares)
    elapsed = _lookup(result, "time_total_s")
    progress: dict[str, Any] = {DONE_KEY: round(100.0 * done, 1)}
    if done >= 1.0:
        progress[ETA_KEY] = _clock(0)
    elif done > 0 and elapsed is not None:
        progress[ETA_KEY] = _clock(elapsed * (1.0 - done) / done)
    return progress


class BudgetCallback(Callback):
    """Adds the share of the stop budget done and an ETA to each result (Tune lets callbacks edit it in place)."""

    def __init__(self, stop: Mapping[str, float]) -> None:
        self.stop = dict(stop)

    def on_trial_result(self, iteration: int, trials: list, trial: Any, result: dict[str, Any], **info: Any) -> None:
        result.update(budget_progress(result, self.stop))


def progress_reporter(swept: Iterable[str]) -> CLIReporter:
    """A CLIReporter whose parameter columns are the study's swept keys (`tp/coeff`, `seed`, ...)."""
    parameters = {key: key.replace("/", ".") for key in swept}
    return CLIReporter(
        metric_columns=METRIC_COLUMNS,
        parameter_columns=parameters,
        max_report_frequency=REPORT_EVERY_S,
        sort_by_metric=False,
    )
