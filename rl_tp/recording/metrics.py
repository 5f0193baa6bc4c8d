"""TP metrics in every result column and as Ray metrics (gauges) for the dashboard.

Tune's results and TensorBoard already hold the `learners/<module>/tp_*`
values, but some appear only once N is known or predictions vary, and Tune's
`progress.csv` fixes its columns at the first row. This Tune callback gives
every TP module all TP keys (NaN until known) and mirrors the latest values
per trial and module into `ray.util.metrics.Gauge`s named `rl_tp_<metric>`,
which the nodes' metrics endpoints serve to Prometheus and the dashboard.

What Prometheus sees is `ray_rl_tp_<metric>_1{trial=..., module=...}`: Ray 2.61
prefixes every metric with `ray_` and registers it with the unit "1", which its
OpenTelemetry Prometheus exporter appends (Ray's own metrics alike, e.g.
`ray_node_cpu_utilization_1`). The names here stay unit-free, as Ray's API takes
them; docs/studies.md and `cluster/grafana/rl_tp_grafana_dashboard.json` use the
served names (the dashboard matches them with or without the suffix).
"""

from __future__ import annotations

from typing import Any

from ray.tune import Callback
from ray.util.metrics import Gauge

TP_METRICS = (
    "tp_loss",
    "tp_prediction_mean",
    "tp_target_mean",
    "tp_episode_len_mean",
    "tp_prediction_target_corr",
    "tp_valid_fraction",
)
GAUGE_PREFIX = "rl_tp_"
DESCRIPTIONS = {
    "tp_loss": "Terminal Prediction loss (MSE) of the latest training iteration",
    "tp_prediction_mean": "Mean TP head prediction in [0, 1]",
    "tp_target_mean": "Mean TP target min(1, i/N)",
    "tp_episode_len_mean": "N, the running mean length of completed episodes",
    "tp_prediction_target_corr": "Pearson correlation of TP predictions and targets",
    "tp_valid_fraction": "Fraction of training steps with a valid TP target",
}


class TPMetricsCallback(Callback):
    """Completes each result's TP keys and sets one gauge per TP metric, per trial and module."""

    def __init__(self) -> None:
        super().__init__()
        self._gauges: dict[str, Gauge] = {}

    def _gauge(self, metric: str) -> Gauge:
        if metric not in self._gauges:
            self._gauges[metric] = Gauge(
                GAUGE_PREFIX + metric, description=DESCRIPTIONS[metric], tag_keys=("trial", "module")
            )
        return self._gauges[metric]

    def on_trial_result(self, iteration: int, trials: list, trial, result: dict[str, Any], **info) -> None:
        for module_id, values in (result.get("learners") or {}).items():
            if not isinstance(values, dict) or "tp_loss" not in values:
                continue
            for metric in TP_METRICS:
                value = values.setdefault(metric, float("nan"))
                if isinstance(value, (int, float)) and value == value:
                    self._gauge(metric).set(float(value), tags={"trial": str(trial), "module": str(module_id)})

    def __getstate__(self) -> dict[str, Any]:
        # Gauges hold Cython handles; they are recreated lazily after Tune restores this callback.
        return {**self.__dict__, "_gauges": {}}
