"""Where the study file's names lead: algorithm classes, environments, network presets.

A study file names its algorithm (`A3C`, `IMPALA`, `APPO`, `PPO`), its environment id and its
network preset as strings; this module turns them into the classes and functions that build
them. The study package imports them by name, when a study asks, so that `rl_tp.study` does not
depend at import time on the algorithm, model and environment packages (which import the TP
code, RLlib and the simulators) and a study names only the RLlib algorithm it runs.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

import gymnasium as gym

ALGORITHMS: dict[str, tuple[str, str]] = {
    "A3C": ("rl_tp.algorithms", "A3CConfig"),
    "IMPALA": ("ray.rllib.algorithms.impala", "IMPALAConfig"),
    "APPO": ("ray.rllib.algorithms.appo", "APPOConfig"),
    "PPO": ("ray.rllib.algorithms.ppo", "PPOConfig"),
}

DEFAULT_NETWORK = "default"
"""RLlib's default model for the algorithm: no preset is applied."""


def algorithm_config_class(name: str) -> type:
    """The `AlgorithmConfig` subclass for `name`; raises ImportError if it cannot load."""
    module_name, class_name = ALGORITHMS[name]
    return getattr(importlib.import_module(module_name), class_name)


def network_presets() -> tuple[str, ...]:
    """All valid `network` names: `default` plus `rl_tp.models.NETWORK_PRESETS`."""
    models = importlib.import_module("rl_tp.models")
    return (DEFAULT_NETWORK,) + tuple(name for name in models.NETWORK_PRESETS if name != DEFAULT_NETWORK)


def network_preset_function() -> Callable:
    """`rl_tp.models.apply_network_preset`, which applies a non-default preset to an algorithm config."""
    return importlib.import_module("rl_tp.models").apply_network_preset


def register_project_envs() -> None:
    """Make the project's environments known to gymnasium (importing `rl_tp` registers them)."""
    importlib.import_module("rl_tp")


def env_exists(env_id: str) -> bool:
    """Whether gymnasium knows `env_id` (after registering the project's envs)."""
    register_project_envs()
    return env_id in gym.registry
