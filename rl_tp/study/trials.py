"""The study's trials as Tune will create them, without starting Ray (for `--dry-run`).

Tune's own variant generator expands the param space (and draws sampled values
from the same seeded random state the run uses, `rl_tp.study.search`), so
the list, its order, its count and its values are exactly what `Tuner.fit()`
would run.
"""

from __future__ import annotations

from typing import Any

from rl_tp.study.schema import Study
from rl_tp.study.search import expand

ALWAYS_SHOWN = (("env", "id"), ("tp", "coeff"), ("seed",))


def expand_trials(study: Study) -> list[tuple[dict[tuple[str, ...], Any], dict[str, Any]]]:
    """Every trial as (swept path -> value, fully resolved trial settings)."""
    variants = []
    for resolved, settings in expand(study):
        swept = {tuple(str(p) for p in path): value for path, value in resolved.items()}
        variants.append((swept, settings))
    return variants


def describe_trial(index: int, swept: dict[tuple[str, ...], Any], settings: dict[str, Any]) -> str:
    """One dry-run line: algorithm, environment, tp coeff, seed, then every other swept key."""
    parts = [
        f"trial {index}:",
        f"algorithm={settings['algorithm']}",
        f"env={settings['env']['id']}",
        f"tp.coeff={settings['tp']['coeff']:g}",
        f"seed={settings['seed']}",
    ]
    parts += [f"{'.'.join(path)}={value}" for path, value in swept.items() if path not in ALWAYS_SHOWN]
    return " ".join(parts)


def _safe(text: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_.=," else "-" for ch in text)


def trial_name(trial) -> str:
    """`<ALGO>_<env id>_<trial id>`: readable in Tune's table and in `episodes.csv`."""
    return f"{trial.trainable_name}_{_safe(str(trial.config['env']['id']))}_{trial.trial_id}"


def trial_dirname(trial) -> str:
    """The trial's folder: its name plus Tune's tag of swept values (e.g. `0_seed=0,coeff=0.0000`)."""
    return _safe(f"{trial_name(trial)}_{trial.experiment_tag}")[:200]
