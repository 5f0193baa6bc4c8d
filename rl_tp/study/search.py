"""Hyperparameter search: the study's sweeps and `search:` section as Ray Tune objects.

The study file writes sweeps as plain mappings (`{grid_search: [...]}`,
`{choice: [...]}`, `{uniform: [low, high]}`, `{loguniform: [low, high]}`);
`tune_space` turns them into what Tune's `param_space` takes. Sampled values
are drawn by Tune's own `BasicVariantGenerator` from a seeded random state
(`search.seed`), and `expand` draws them the same way, so `--dry-run` lists
exactly the trials (and values) that `Tuner.fit()` then runs.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

from rl_tp.validation import GRID, sweep_kind

if TYPE_CHECKING:
    from rl_tp.study.schema import Scheduler, Study

STRICT_METRIC_CHECKING = "TUNE_DISABLE_STRICT_METRIC_CHECKING"


def tune_space(value: Any) -> Any:
    """A study value with every sampled sweep replaced by Tune's search space (grids stay as they are)."""
    from ray import tune

    kind = sweep_kind(value)
    if kind == GRID:
        return {GRID: [tune_space(item) for item in value[GRID]]}
    if kind == "choice":
        return tune.choice([tune_space(item) for item in value[kind]])
    if kind == "uniform":
        return tune.uniform(*value[kind])
    if kind == "loguniform":
        return tune.loguniform(*value[kind])
    if isinstance(value, dict):
        return {k: tune_space(v) for k, v in value.items()}
    return value


def expand(study: Study) -> list[tuple[dict, dict[str, Any]]]:
    """Every trial as (resolved path -> value, trial settings), drawn as `BasicVariantGenerator` draws them.

    Tune's generator runs `generate_variants` once per sample on one random state
    seeded with `search.seed`; so does this.
    """
    from ray.tune.search.variant_generator import generate_variants

    space = study.param_space()
    random_state = np.random.default_rng(study.search.seed)
    return [
        variant
        for _ in range(study.search.num_samples)
        for variant in generate_variants(space, random_state=random_state)
    ]


def scheduler(spec: Scheduler):
    """Tune's scheduler for the study's `search.scheduler` section."""
    from ray.tune.schedulers import ASHAScheduler

    from rl_tp.study.schema import SCHEDULER_TIME_KEYS

    # A trial's first results may lack the metric (no episode finished yet); ASHA waits for it,
    # but Tune's strict check would fail the trial. Set in the driver, where Tune checks.
    os.environ.setdefault(STRICT_METRIC_CHECKING, "1")
    return ASHAScheduler(
        time_attr=SCHEDULER_TIME_KEYS[spec.time_attr],
        metric=spec.metric,
        mode=spec.mode,
        max_t=spec.max_t,
        grace_period=spec.grace_period,
        reduction_factor=spec.reduction_factor,
    )


def tune_config_kwargs(study: Study) -> dict[str, Any]:
    """`TuneConfig` arguments: the seeded variant generator (with the concurrency limit), samples, scheduler."""
    from ray.tune.search import BasicVariantGenerator

    kwargs: dict[str, Any] = {
        # Tune builds this same generator when given max_concurrent_trials alone; ours is also seeded.
        "search_alg": BasicVariantGenerator(
            max_concurrent=study.resources.concurrent_trials or 0, random_state=study.search.seed
        ),
        "num_samples": study.search.num_samples,
    }
    if study.search.scheduler is not None:
        kwargs["scheduler"] = scheduler(study.search.scheduler)
    return kwargs
