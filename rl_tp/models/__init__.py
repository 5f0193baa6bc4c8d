"""Network presets: the paper's networks (and MinAtar's) as RLlib catalogs, for every algorithm.

`apply_network_preset(config, name)` swaps the shared encoder of RLlib's
default actor-critic module for the paper's network; the pi, value and TP
heads stay RLlib's (and rl_tp's) and sit on its output. It composes with
`rl_tp.with_terminal_prediction` in either order: it only sets the spec's
`catalog_class` and keeps whatever module class the spec already names.

May import: the foundation modules only (a preset is an encoder; it needs no TP code).
"""

from __future__ import annotations

import dataclasses

from ray.rllib.algorithms.algorithm_config import AlgorithmConfig
from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
from ray.rllib.core.rl_module.rl_module import RLModuleSpec

from rl_tp._seams.rllib import user_model_config
from rl_tp.models.atari import PaperAtariCatalog
from rl_tp.models.bipedal import PaperBipedalCatalog
from rl_tp.models.catalog import PaperNetworkCatalog
from rl_tp.models.minatar import MinAtarCatalog
from rl_tp.models.pommerman import PaperPommermanCatalog

NETWORK_PRESETS = ("default", "paper_atari", "paper_bipedal", "paper_pommerman", "minatar")

PRESET_CATALOGS: dict[str, type[PaperNetworkCatalog] | None] = {
    "default": None,
    "paper_atari": PaperAtariCatalog,
    "paper_bipedal": PaperBipedalCatalog,
    "paper_pommerman": PaperPommermanCatalog,
    "minatar": MinAtarCatalog,
}

# The paper's heads are single linear layers on the shared trunk's output.
PRESET_MODEL_CONFIG = {"vf_share_layers": True, "head_fcnet_hiddens": []}


def apply_network_preset(config: AlgorithmConfig, name: str) -> AlgorithmConfig:
    """Return a copy of `config` whose RLModule uses network preset `name`.

    Args:
        config: Any algorithm config whose default module is one of RLlib's
            actor-critic modules (PPO, IMPALA, APPO, rl_tp's A3C), with or
            without `with_terminal_prediction` applied.
        name: One of `NETWORK_PRESETS`; "default" returns `config` unchanged.

    Raises:
        ValueError: for an unknown `name`, a config with `vf_share_layers=False`,
            or a multi-agent module spec.
    """
    if name not in PRESET_CATALOGS:
        raise ValueError(f"Unknown network preset {name!r}; choose one of {list(NETWORK_PRESETS)}")
    catalog_class = PRESET_CATALOGS[name]
    if catalog_class is None:
        return config

    # The spec the algorithm would build: the user's (module class, model config) over its default.
    spec = config.rl_module_spec
    if not isinstance(spec, RLModuleSpec):
        raise ValueError(f"Network presets configure a single-agent RLModuleSpec, got {type(spec).__name__}")
    spec_model_config = _as_dict(spec.model_config or {})
    for model_config in (user_model_config(config), spec_model_config):
        if model_config.get("vf_share_layers") is False:
            raise ValueError(f"Network preset {name!r} is a shared trunk, but model_config sets vf_share_layers=False")

    config = config.copy(copy_frozen=False)
    spec.catalog_class = catalog_class
    # In the spec, the preset's settings win over (and survive) later `config.rl_module(model_config=...)` calls.
    spec.model_config = {**spec_model_config, **PRESET_MODEL_CONFIG}
    config.rl_module(rl_module_spec=spec)
    return config


def _as_dict(model_config: dict | DefaultModelConfig) -> dict:
    return dataclasses.asdict(model_config) if dataclasses.is_dataclass(model_config) else dict(model_config)


__all__ = [
    "NETWORK_PRESETS",
    "MinAtarCatalog",
    "PaperAtariCatalog",
    "PaperBipedalCatalog",
    "PaperPommermanCatalog",
    "apply_network_preset",
]
