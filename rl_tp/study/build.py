"""One trial's settings -> an RLlib `AlgorithmConfig`, and the trainable Tune runs.

Tune resolves the study's `grid_search` entries into a plain dict per trial
(see `Study.param_space`). `StudyTrainable` builds the RLlib config from that
dict inside the trial, so every study key, the network preset included, can
be swept, and `params.json` of each trial records the study's own keys.
"""

from __future__ import annotations

from typing import Any

from ray.rllib.algorithms.algorithm_config import AlgorithmConfig
from ray.rllib.callbacks.callbacks import RLlibCallback
from ray.rllib.utils import force_list
from ray.tune.result import TRIAL_INFO

from rl_tp.recording.episodes import EpisodeRecorder
from rl_tp.study import components
from rl_tp.tp.config import with_terminal_prediction

TRIAL_KEYS = frozenset({"algorithm", "env", "network", "tp", "seed", "resources", "rllib"})


def is_trial_settings(config: Any) -> bool:
    return isinstance(config, dict) and TRIAL_KEYS <= set(config)


def build_algorithm_config(trial: dict[str, Any]) -> AlgorithmConfig:
    """The RLlib config of one resolved trial (no `grid_search` left in `trial`).

    Order matters: the network preset first, then the user's `rllib:` block
    (so it can refine the preset), then the study's own keys, then TP.
    """
    components.register_project_envs()
    config = components.algorithm_config_class(trial["algorithm"])()
    if trial["network"] != components.DEFAULT_NETWORK:
        config = components.network_preset_function()(config, trial["network"])
    for method, kwargs in trial["rllib"].items():
        getattr(config, method)(**kwargs)
    resources = trial["resources"]
    config.environment(env=trial["env"]["id"], env_config=dict(trial["env"]["config"]))
    config.env_runners(
        num_env_runners=resources["env_runners"],
        num_envs_per_env_runner=resources["envs_per_env_runner"],
        num_cpus_per_env_runner=resources["cpus_per_env_runner"],
    )
    config.resources(num_cpus_for_main_process=resources["cpus_for_main_process"])
    gpus = resources.get("gpus_per_learner", 0)
    if gpus:
        if trial["algorithm"] == "A3C":
            raise ValueError(
                "resources.gpus_per_learner: A3C's learners run on CPUs (the central one in the driver); "
                "use IMPALA, APPO or PPO for GPU learners"
            )
        config.learners(num_gpus_per_learner=gpus)
    if config.num_learners == 0 and config.num_cpus_per_learner == "auto":
        # The local learner lives in the main process; RLlib would reserve 1 CPU for it.
        config.learners(num_cpus_per_learner=resources["cpus_for_main_process"])
    config.debugging(seed=int(trial["seed"]))
    config.fault_tolerance(restart_failed_env_runners=True)
    callbacks = [cb for cb in force_list(config.callbacks_class) if cb is not RLlibCallback]
    config.callbacks(callbacks + [EpisodeRecorder])
    tp = trial["tp"]
    return with_terminal_prediction(
        config,
        tp_coeff=tp["coeff"],
        clip=tp["clip"],
        estimator=tp["estimator"],
        window=tp["window"],
        ema_decay=tp["ema_decay"],
        head=tp["head"],
    )


class StudyTrainableMixin:
    """Lets an RLlib `Algorithm` class accept a study trial's settings dict as config.

    Tune passes the trial's identity inside the config dict, where Tune's
    `Trainable` would read it; the settings dict is turned into RLlib's config
    object first, which drops it, so it is kept here, before `setup()` runs, for
    `trial_name` (which names the trial's TP tracker actor) and `trial_id`.
    Otherwise they are Tune's own.
    """

    def __init__(self, config: Any = None, **kwargs: Any) -> None:
        if is_trial_settings(config):
            self._study_trial_info = config.get(TRIAL_INFO)
            config = build_algorithm_config(config)
        super().__init__(config=config, **kwargs)

    @property
    def trial_name(self) -> str:
        info = getattr(self, "_study_trial_info", None)
        return info.trial_name if info else super().trial_name

    @property
    def trial_id(self) -> str:
        info = getattr(self, "_study_trial_info", None)
        return info.trial_id if info else super().trial_id

    @classmethod
    def default_resource_request(cls, config: Any):
        if is_trial_settings(config):
            config = build_algorithm_config(config).to_dict()
        return super().default_resource_request(config)


def study_trainable(algorithm: str) -> type:
    """The Tune trainable for `algorithm` (named after it, so trial names read `PPO_...`)."""
    algo_class = components.algorithm_config_class(algorithm)().algo_class
    return type(algorithm, (StudyTrainableMixin, algo_class), {"__module__": __name__})
