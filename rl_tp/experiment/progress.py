"""What Tune's live table shows: per trial, env steps, env steps/s and the latest mean return."""

from __future__ import annotations

from typing import Iterable

from ray.tune import CLIReporter

from rl_tp.experiment.episodes import THROUGHPUT_KEY

METRIC_COLUMNS = {
    "training_iteration": "iter",
    "env_runners/num_env_steps_sampled_lifetime": "env steps",
    THROUGHPUT_KEY: "env steps/s",
    "env_runners/episode_return_mean": "mean return",
    "time_total_s": "time (s)",
}
REPORT_EVERY_S = 30


def progress_reporter(swept: Iterable[str]) -> CLIReporter:
    """A CLIReporter whose parameter columns are the study's swept keys (`tp/coeff`, `seed`, ...)."""
    parameters = {key: key.replace("/", ".") for key in swept}
    return CLIReporter(
        metric_columns=METRIC_COLUMNS,
        parameter_columns=parameters,
        max_report_frequency=REPORT_EVERY_S,
        sort_by_metric=False,
    )
