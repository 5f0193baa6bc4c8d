"""`with_terminal_prediction`: add TP to an RLlib algorithm config in one call.

It returns a copy of the config with the TP head, the target connector, the
tracker callback and the TP learner wired in, on top of whatever the user
already set (model config, callbacks, learner connectors, custom module or
learner classes). All TP options travel in `learner_config_dict` under
`tp_*` keys, so Ray Tune can sweep them (`tp_coeff=tune.grid_search([...])`).
"""

from __future__ import annotations

from typing import Any

from ray.rllib.algorithms.algorithm_config import AlgorithmConfig
from ray.rllib.algorithms.appo import APPOConfig
from ray.rllib.algorithms.impala import IMPALAConfig
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.callbacks.callbacks import RLlibCallback
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.utils import force_list

from rl_tp._seams.rllib import user_learner_connector, user_model_config
from rl_tp.tp.callbacks import TerminalPredictionCallback
from rl_tp.tp.learner import TPAPPOTorchLearner, TPIMPALATorchLearner, TPPPOTorchLearner, with_tp_loss
from rl_tp.tp.module import TPAPPOTorchRLModule, TPPPOTorchRLModule, with_tp_head
from rl_tp.tp.options import SIGMOID, TP_HEAD_KEY, check_tp_option, check_tp_options
from rl_tp.tp.targets import AddTerminalPredictionTargets

DEFAULT_TP_COEFF = 0.5
CPU_FRIENDLY_SAMPLER_TIMEOUT_S = 0.01

# Config class -> (TP learner class, TP module class). Most specific first: APPOConfig
# subclasses IMPALAConfig. Other algorithms (the project's A3C) register themselves.
_TP_ALGORITHMS: list[tuple[type[AlgorithmConfig], type, type]] = [
    (APPOConfig, TPAPPOTorchLearner, TPAPPOTorchRLModule),
    (IMPALAConfig, TPIMPALATorchLearner, TPPPOTorchRLModule),
    (PPOConfig, TPPPOTorchLearner, TPPPOTorchRLModule),
]


def register_tp_algorithm(config_class: type[AlgorithmConfig], learner_class: type, module_class: type) -> None:
    """Teach `with_terminal_prediction` another algorithm (checked before the built-ins)."""
    _TP_ALGORITHMS.insert(0, (config_class, learner_class, module_class))


def validate_tp_coeff(value: Any) -> Any:
    """Check `tp_coeff` (a number >= 0, or a Tune grid_search of such numbers)."""
    return check_tp_option("coeff", value)


def tp_options(
    tp_coeff: Any = DEFAULT_TP_COEFF,
    *,
    clip: bool = True,
    estimator: str = "mean",
    window: int = 100,
    ema_decay: float = 0.99,
    head: str = SIGMOID,
) -> dict[str, Any]:
    """Validated TP options as the `learner_config_dict` entries the TP parts read.

    The rules are `rl_tp.tp.options.TPOptions`, the same the study file's `tp:` section follows.
    """
    values = check_tp_options(
        {
            "coeff": tp_coeff,
            "clip": clip,
            "estimator": estimator,
            "window": window,
            "ema_decay": ema_decay,
            "head": head,
        }
    )
    return {f"tp_{name}": value for name, value in values.items()}


def with_terminal_prediction(
    config: AlgorithmConfig, tp_coeff: Any = DEFAULT_TP_COEFF, **options: Any
) -> AlgorithmConfig:
    """Return a copy of `config` that trains with the Terminal Prediction auxiliary task.

    Args:
        config: An `IMPALAConfig`, `APPOConfig`, `PPOConfig` or `rl_tp` `A3CConfig`.
        tp_coeff: lambda_TP in the paper's units (>= 0, default 0.5, the paper's); 0 trains the
            base algorithm exactly. May be a `ray.tune.grid_search([...])`. Each learner turns it
            into the weight its loss needs (`rl_tp.tp.units`): lambda_TP on A3C's summed loss,
            lambda_TP / 20 on the mean losses of IMPALA, APPO and PPO.
        **options: `clip` (default True), `estimator` ("mean" of the last `window`
            episodes, default, or "ema" with `ema_decay`), `window` (100), `ema_decay` (0.99),
            `head` ("sigmoid", the paper's, default; or "linear", the authors' continuous-control
            code's, which regresses unclipped targets: use it with `clip=False`).
    """
    wiring = next(((learner, module) for cls, learner, module in _TP_ALGORITHMS if isinstance(config, cls)), None)
    if wiring is None:
        supported = ", ".join(cls.__name__ for cls, _, _ in _TP_ALGORITHMS)
        raise ValueError(f"with_terminal_prediction supports {supported}; got {type(config).__name__}")
    tp_learner_class, tp_module_class = wiring
    settings = tp_options(tp_coeff, **options)
    config = config.copy(copy_frozen=False)

    model_config = user_model_config(config)
    if model_config.get("vf_share_layers") is False:
        raise ValueError("Terminal Prediction needs the shared trunk, but model_config sets vf_share_layers=False")
    # The head's output is the module's business: it reads `tp_head` from the model config.
    config.rl_module(model_config={**model_config, "vf_share_layers": True, TP_HEAD_KEY: settings["tp_head"]})

    # The spec the algorithm would build: the user's (catalog, model config, module class) over its default.
    spec = config.rl_module_spec
    if isinstance(spec, RLModuleSpec):
        default_module = config.get_default_rl_module_spec().module_class
        spec.module_class = tp_module_class if spec.module_class is default_module else with_tp_head(spec.module_class)
    else:
        spec = RLModuleSpec(module_class=tp_module_class)
    config.rl_module(rl_module_spec=spec)

    # A learner class of the user's own is extended; the algorithm's default one is replaced by its TP version.
    learner_class = config.learner_class
    learner_class = (
        tp_learner_class if learner_class is config.get_default_learner_class() else with_tp_loss(learner_class)
    )
    config.learners(
        learner_class=learner_class,
        learner_connector=TPLearnerConnectorFactory(user_learner_connector(config)),
        learner_config_dict={**config.learner_config_dict, **settings},
    )

    existing = [cb for cb in force_list(config.callbacks_class) if cb is not RLlibCallback]
    if TerminalPredictionCallback not in existing:
        existing.append(TerminalPredictionCallback)
    config.callbacks(existing)

    if isinstance(config, IMPALAConfig) and config.timeout_s_sampler_manager == 0.0:
        # IMPALA's default 0.0 busy-spins the driver and starves small machines.
        config.training(timeout_s_sampler_manager=CPU_FRIENDLY_SAMPLER_TIMEOUT_S)
    return config


class TPLearnerConnectorFactory:
    """Learner-connector factory: the user's pieces, then `AddTerminalPredictionTargets`.

    A class rather than a closure so configs stay picklable for Ray and Tune.
    """

    def __init__(self, user_factory=None) -> None:
        self.user_factory = user_factory

    def __call__(self, input_observation_space, input_action_space, *args):
        pieces = []
        if self.user_factory is not None:
            pieces = force_list(self.user_factory(input_observation_space, input_action_space, *args))
            if any(isinstance(p, AddTerminalPredictionTargets) for p in pieces):
                return pieces
        return pieces + [AddTerminalPredictionTargets()]
