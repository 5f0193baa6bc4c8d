"""RLlib internals rl_tp needs and RLlib has no public API for (see `rl_tp._seams`).

Each function names, in its comment, the public API it stands in for (or says
that none exists) and why that one does not do. `tests/test_seams.py` checks
every name used here on the installed RLlib.

Hot paths: the A3C sampler calls `env_step_function` and `exploration_forward`
once per rollout (or per module) and then calls what they return, so no
per-step call goes through this module.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ray.actor import ActorHandle
    from ray.rllib.algorithms.algorithm import Algorithm
    from ray.rllib.algorithms.algorithm_config import AlgorithmConfig
    from ray.rllib.core.learner.learner import Learner
    from ray.rllib.core.learner.torch.torch_learner import TorchLearner
    from ray.rllib.core.rl_module.rl_module import RLModule
    from ray.rllib.env.env_runner_group import EnvRunnerGroup
    from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

RESTORED_COUNTER = "total_num_restored_workers"
"""The key under which `Algorithm.restore_env_runners` counts restored EnvRunners in `Algorithm._counters`."""


# ---- AlgorithmConfig -------------------------------------------------------------------------


def user_model_config(config: AlgorithmConfig) -> dict[str, Any]:
    """The model config as the user set it (`rl_module(model_config=...)`), as a new dict.

    Public API: `AlgorithmConfig.model_config`, which also merges in the
    algorithm's own defaults (PPO and APPO add `vf_share_layers=False`), so it
    cannot tell a user's `vf_share_layers=False`, which TP and the network
    presets refuse, from RLlib's default, which they override.
    """
    model_config = config._model_config
    return dataclasses.asdict(model_config) if dataclasses.is_dataclass(model_config) else dict(model_config)


def user_learner_connector(config: AlgorithmConfig) -> Callable | None:
    """The learner-connector factory the user passed to `learners(learner_connector=...)`, or None.

    Public API: none. `AlgorithmConfig.build_learner_connector()` builds the
    whole pipeline from it; TP must wrap the factory itself, so the user's
    pieces keep their place before RLlib's defaults and TP's targets.
    """
    return config._learner_connector


def user_env_runner_connectors(config: AlgorithmConfig) -> tuple[Callable | None, Callable | None]:
    """The env-to-module and module-to-env connector factories the user set (`env_runners(...)`), or None.

    Public API: none. `build_env_to_module_connector(env)` and
    `build_module_to_env_connector(env)` build RLlib's default pipelines even
    when the user set nothing, so they cannot tell A3C's validation whether a
    custom connector (which its lean sampler would not run) was asked for.
    """
    return config._env_to_module_connector, config._module_to_env_connector


def config_error(config: AlgorithmConfig, message: str) -> None:
    """Report an invalid setting from `validate()` the way RLlib's own configs do.

    Public API: none. `AlgorithmConfig._value_error` raises a ValueError with
    RLlib's hint on `experimental(_validate_config=False)`, or only logs when
    the user turned validation off; a plain `raise ValueError` would ignore
    that setting and word the error differently from RLlib's own checks.
    """
    config._value_error(message)


# ---- Learner and EnvRunner ------------------------------------------------------------------


def learner_connector(learner: Learner) -> Any:
    """The Learner's learner-connector pipeline (built in `Learner.build()`), or None.

    Public API: none. `Learner.update()` runs it internally, but an A3C worker
    needs the train batch to compute gradients without an update, and the TP
    learner sets options on the pipeline's TP piece.
    """
    return learner._learner_connector


def weights_seq_no(owner: Any) -> int:
    """The weights version of a `Learner` or `EnvRunner` (how many updates produced its weights).

    Public API: `get_state()[WEIGHTS_SEQ_NO]`. On a Learner that builds the whole
    state (with TP, a round trip to the tracker actor), too slow for A3C's once
    per update.
    """
    return owner._weights_seq_no


def set_weights_seq_no(owner: Any, version: int) -> None:
    """Set the weights version of a `Learner` (after A3C's own update) or `EnvRunner` (new weights).

    Public API: `set_state({WEIGHTS_SEQ_NO: version, ...})`. The Learner counts
    only its own `update()` calls, which A3C's central learner does not make;
    the EnvRunner's `set_state` skips weights older than its own version, which
    the driver sends after restoring a checkpoint.
    """
    owner._weights_seq_no = version


def steps_without_scaler_or_scheduler(learner: TorchLearner) -> bool:
    """Whether a `TorchLearner` steps its optimizers with no AMP grad scaler and no torch lr scheduler.

    Public API: none. `AlgorithmConfig.experimental(_torch_grad_scaler_class=...,
    _torch_lr_scheduler_classes=...)` asks for them, and the learner keeps what it built from them
    in `_grad_scalers` and `_lr_scheduler_classes`, which its `apply_gradients` reads. A3C's central
    step (`A3CTorchLearner.apply_gradients`) steps the optimizers itself only where both are off.
    """
    return learner._grad_scalers is None and learner._lr_scheduler_classes is None


def env_step_function(env_runner: SingleAgentEnvRunner) -> Callable[[Any], Any]:
    """`EnvRunner._try_env_step`, bound: one vector-env step with RLlib's env-step fault handling.

    Returns `ENV_STEP_FAILURE` when the step failed and RLlib recreated the env
    (`restart_failed_sub_environments`). Public API: none; `sample()` steps the
    env through it. Fetch it once per rollout: the call it returns is the hot path.
    """
    return env_runner._try_env_step


def reset_envs(env_runner: SingleAgentEnvRunner, seed: int | None) -> tuple[Any, Any]:
    """`EnvRunner._try_env_reset`: reset the vector env with RLlib's fault handling; (observations, infos).

    Public API: none; `sample()` resets through it.
    """
    return env_runner._try_env_reset(seed=seed)


def env_runner_seed(env_runner: SingleAgentEnvRunner) -> int | None:
    """The seed RLlib derived for this EnvRunner's envs (`config.seed` + worker index), or None.

    Public API: none; `EnvRunner.__init__` computes it and `sample()` seeds the
    first reset with it.
    """
    return env_runner._seed


def request_initial_reset(env_runner: SingleAgentEnvRunner) -> None:
    """Make RLlib's own `sample()` reset (and reseed) the envs before its next episode.

    Public API: `sample(force_reset=True)`, which only a caller of `sample()`
    can pass and which resets without reseeding.
    """
    env_runner._needs_initial_reset = True


def callback_objects(env_runner: SingleAgentEnvRunner) -> list:
    """The EnvRunner's `RLlibCallback` instances, as `sample()` passes them to `make_callback`.

    Public API: none (`config.callbacks_class` holds classes; the EnvRunner owns the instances).
    """
    return env_runner._callbacks


def log_episode_metrics(
    env_runner: SingleAgentEnvRunner, length: int, episode_return: float, duration_s: float
) -> None:
    """Log one finished episode's length, return and duration as RLlib's sampler does.

    Public API: none; `sample()` logs them from its own `SingleAgentEpisode` objects.
    """
    env_runner._log_episode_metrics(length, episode_return, duration_s)


def count_sampled(env_runner: SingleAgentEnvRunner, env_steps: int, episodes_done: int) -> None:
    """Add one rollout to RLlib's sampling counters (`num_env_steps_sampled`, ...) as `sample()` does.

    Public API: none.
    """
    env_runner._increase_sampled_metrics(env_steps, episodes_done)


# ---- RLModule --------------------------------------------------------------------------------


def exploration_forward(module: RLModule) -> Callable[[dict[str, Any]], dict[str, Any]]:
    """`module._forward_exploration`, bound: the exploration forward pass without the mode switch.

    Public API: `RLModule.forward_exploration`, which on a Torch module also
    walks every submodule with `eval()` (and back) per call: 11% of a K=1 A3C
    worker's time in the profile. The A3C sampler switches to eval mode once
    per rollout instead. Fetch it once per module: the call it returns is the hot path.
    """
    return module._forward_exploration


# ---- EnvRunnerGroup and Algorithm ------------------------------------------------------------


def env_runner_actor(group: EnvRunnerGroup, worker_index: int) -> ActorHandle:
    """The actor handle of one remote EnvRunner, for a request whose ObjectRef the caller waits on.

    Public API: `EnvRunnerGroup.foreach_env_runner_async(...)` with
    `fetch_ready_async_reqs(...)`. It keeps the ObjectRefs to itself and its
    fetch waits until every in-flight request is ready or the timeout passes:
    A3C's driver would hold each worker's new weights until the slowest worker
    answered (A2C's synchrony) or poll with a zero timeout (a busy driver), and
    could not drop the requests in flight when a checkpoint is restored.
    """
    return group._worker_manager.actors()[worker_index]


def mark_env_runner_unhealthy(group: EnvRunnerGroup, worker_index: int) -> None:
    """Mark a remote EnvRunner unhealthy, so RLlib restarts it and `probe_unhealthy_env_runners` restores it.

    Public API: none outside `fetch_ready_async_reqs`, which marks a failed
    worker itself (see `env_runner_actor` for why A3C cannot use it).
    """
    group._worker_manager.set_actor_state(worker_index, healthy=False)


def count_restored_env_runners(algorithm: Algorithm, restored: int) -> None:
    """Count restored EnvRunners as `Algorithm.restore_env_runners` does (A3C overrides that method).

    Public API: none (`Algorithm._counters`).
    """
    algorithm._counters[RESTORED_COUNTER] += restored
