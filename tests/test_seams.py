"""Every private Ray/RLlib/Tune name `rl_tp._seams` relies on exists on the installed Ray and means what it assumes.

Run this first after changing the Ray version (docs/dependencies.md): a
failure names the private thing that moved and the seam function that needs
a new way to reach it; the rest of rl_tp only calls those functions.
"""

from __future__ import annotations

import importlib
import inspect
import logging
import signal
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import ray
import torch
from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core import COMPONENT_METRICS_LOGGER, COMPONENT_OPTIMIZER, COMPONENT_RL_MODULE, DEFAULT_MODULE_ID
from ray.rllib.core.columns import Columns
from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from ray.rllib.core.rl_module.rl_module import RLModule
from ray.rllib.env.env_runner import ENV_STEP_FAILURE
from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner
from ray.rllib.utils.metrics import EPISODE_RETURN_MAX, NUM_ENV_STEPS_SAMPLED, WEIGHTS_SEQ_NO
from ray.tune.logger import CSVLoggerCallback, LoggerCallback

from rl_tp._seams import ray_core, rllib, tune
from rl_tp.algorithms import A3CConfig
from rl_tp.algorithms.a3c.env_runner import A3CEnvRunner
from rl_tp.algorithms.a3c.learner import A3CTorchLearner
from rl_tp.recording.progress_csv import ResumableCSVLoggerCallback

OBS_SPACE = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
ACT_SPACE = gym.spaces.Discrete(2)


def gone(private: str, seam: Any) -> str:
    """The failure message: what changed, which seam function relies on it, what to do."""
    return (
        f"ray {ray.__version__}: {private} is gone or no longer means what "
        f"{seam.__module__}.{seam.__name__} assumes; give that function a new way to reach it "
        "(its comment names the public API it stands in for; see docs/dependencies.md)"
    )


def require(owner: Any, name: str, seam: Any) -> Any:
    """`owner.name`, failing with `gone(...)` if the installed Ray lacks it."""
    label = owner.__name__ if isinstance(owner, type) else type(owner).__name__
    assert hasattr(owner, name), gone(f"{label}.{name}", seam)
    return getattr(owner, name)


def check(holds: bool, private: str, seam: Any) -> None:
    assert holds, gone(private, seam)


# ---- RLlib: AlgorithmConfig ------------------------------------------------------------------


def test_config_keeps_what_the_user_set():
    def factory(*args):
        return []

    config = (
        PPOConfig()
        .rl_module(model_config={"fcnet_hiddens": [7]})
        .learners(learner_connector=factory)
        .env_runners(env_to_module_connector=factory, module_to_env_connector=factory)
    )
    require(config, "_model_config", rllib.user_model_config)
    check(
        rllib.user_model_config(config) == {"fcnet_hiddens": [7]},
        "AlgorithmConfig._model_config",
        rllib.user_model_config,
    )
    require(config, "_learner_connector", rllib.user_learner_connector)
    check(
        rllib.user_learner_connector(config) is factory,
        "AlgorithmConfig._learner_connector",
        rllib.user_learner_connector,
    )
    for name in ("_env_to_module_connector", "_module_to_env_connector"):
        require(config, name, rllib.user_env_runner_connectors)
    check(
        rllib.user_env_runner_connectors(config) == (factory, factory)
        and rllib.user_env_runner_connectors(PPOConfig()) == (None, None),
        "AlgorithmConfig._env_to_module_connector / _module_to_env_connector",
        rllib.user_env_runner_connectors,
    )


def test_config_error_raises_like_rllibs_own_checks():
    require(PPOConfig(), "_value_error", rllib.config_error)
    with pytest.raises(ValueError, match="bad setting"):
        rllib.config_error(PPOConfig(), "bad setting")


def test_rllib_builds_the_module_from_the_public_model_config():
    # A3CConfig puts its shared-trunk default on the public `model_config` property; RLlib must read that one.
    spec = A3CConfig().get_rl_module_spec(spaces={DEFAULT_MODULE_ID: (OBS_SPACE, ACT_SPACE)})
    assert spec.model_config["vf_share_layers"] is True, (
        f"ray {ray.__version__}: RLlib no longer builds the RLModule from AlgorithmConfig.model_config, "
        "where rl_tp.algorithms.a3c.config.A3CConfig puts its shared-trunk default"
    )


# ---- RLlib: Learner --------------------------------------------------------------------------


def build_learner(**experimental: Any) -> A3CTorchLearner:
    """A small A3C learner on a 3-feature Box, with `AlgorithmConfig.experimental(**experimental)`."""
    config = A3CConfig().environment(observation_space=OBS_SPACE, action_space=ACT_SPACE)
    config = config.rl_module(model_config={"fcnet_hiddens": [8]}).experimental(**experimental)
    spec = config.get_multi_rl_module_spec(spaces={DEFAULT_MODULE_ID: (OBS_SPACE, ACT_SPACE)})
    learner = A3CTorchLearner(config=config, module_spec=spec)
    learner.build()
    return learner


@pytest.fixture(scope="module")
def learner():
    return build_learner()


def test_learner_connector_is_the_built_pipeline(learner):
    pipeline = require(learner, "_learner_connector", rllib.learner_connector)
    check(hasattr(pipeline, "connectors"), "Learner._learner_connector (the built pipeline)", rllib.learner_connector)


def check_weights_seq_no_is_in_the_state(owner, name: str, version: int, get_state) -> None:
    """The seam's getter and setter reach the `_weights_seq_no` that `owner`'s state (checkpoint) carries."""
    require(owner, "_weights_seq_no", rllib.weights_seq_no)
    rllib.set_weights_seq_no(owner, version)
    check(
        rllib.weights_seq_no(owner) == get_state()[WEIGHTS_SEQ_NO] == version,
        f"{name}._weights_seq_no",
        rllib.set_weights_seq_no,
    )


def test_learner_weights_seq_no_is_the_checkpointed_version(learner):
    components = [COMPONENT_RL_MODULE, COMPONENT_OPTIMIZER, COMPONENT_METRICS_LOGGER]
    check_weights_seq_no_is_in_the_state(learner, "Learner", 7, lambda: learner.get_state(not_components=components))


def test_a_learner_with_a_torch_lr_scheduler_does_not_step_plainly(learner):
    seam = rllib.steps_without_scaler_or_scheduler
    source = inspect.getsource(TorchLearner.apply_gradients)
    for name in ("_grad_scalers", "_lr_scheduler_classes"):
        require(learner, name, seam)
        check(name in source, f"TorchLearner.apply_gradients reading {name}", seam)
    check(seam(learner), "a default learner's _grad_scalers and _lr_scheduler_classes (None)", seam)
    scheduled = build_learner(
        _torch_lr_scheduler_classes=[lambda optimizer: torch.optim.lr_scheduler.ConstantLR(optimizer, factor=1.0)]
    )
    check(not seam(scheduled), "TorchLearner._lr_scheduler_classes (set from the config)", seam)
    # A3C's step sets each gradient on the key it is given: a torch learner's parameter reference.
    param = next(iter(learner.module[DEFAULT_MODULE_ID].parameters()))
    assert learner.get_param_ref(param) is param


# ---- RLlib: EnvRunner and RLModule -----------------------------------------------------------


@pytest.fixture(scope="module")
def env_runner():
    config = A3CConfig().environment("CartPole-v1").rl_module(model_config={"fcnet_hiddens": [8]}).debugging(seed=3)
    runner = A3CEnvRunner(config=config, worker_index=1, num_workers=1)
    yield runner
    runner.stop()


def test_env_runner_resets_and_steps_with_rllibs_fault_handling(env_runner):
    require(env_runner, "_seed", rllib.env_runner_seed)
    check(
        rllib.env_runner_seed(env_runner) == 3 + 1,
        "EnvRunner._seed (config.seed + worker index)",
        rllib.env_runner_seed,
    )
    require(env_runner, "_try_env_reset", rllib.reset_envs)
    observations, _ = rllib.reset_envs(env_runner, seed=0)
    check(observations.shape == (1, 4), "EnvRunner._try_env_reset", rllib.reset_envs)
    require(env_runner, "_try_env_step", rllib.env_step_function)
    results = rllib.env_step_function(env_runner)(np.zeros(1, dtype=np.int64))
    check(results is not ENV_STEP_FAILURE and len(results) == 5, "EnvRunner._try_env_step", rllib.env_step_function)


def test_env_runner_initial_reset_flag_makes_sample_start_afresh(env_runner):
    require(env_runner, "_needs_initial_reset", rllib.request_initial_reset)
    (first,) = SingleAgentEnvRunner.sample(env_runner, num_timesteps=2)
    (continued,) = SingleAgentEnvRunner.sample(env_runner, num_timesteps=2)
    assert continued.id_ == first.id_ and continued.t_started == 2  # The same episode goes on.
    rllib.request_initial_reset(env_runner)
    (fresh,) = SingleAgentEnvRunner.sample(env_runner, num_timesteps=2)
    check(
        fresh.id_ != first.id_ and fresh.t_started == 0,
        "SingleAgentEnvRunner._needs_initial_reset (read by sample())",
        rllib.request_initial_reset,
    )


def test_env_runner_callbacks_and_metrics(env_runner):
    callbacks = require(env_runner, "_callbacks", rllib.callback_objects)
    check(
        isinstance(callbacks, list),
        "SingleAgentEnvRunner._callbacks (its RLlibCallback objects)",
        rllib.callback_objects,
    )
    require(env_runner, "_log_episode_metrics", rllib.log_episode_metrics)
    require(env_runner, "_increase_sampled_metrics", rllib.count_sampled)
    sampled = env_runner.metrics.peek(NUM_ENV_STEPS_SAMPLED, default=0)
    rllib.log_episode_metrics(env_runner, 10, 12345.0, 0.01)
    rllib.count_sampled(env_runner, 20, 1)
    metrics = env_runner.metrics
    check(
        metrics.peek(NUM_ENV_STEPS_SAMPLED) == sampled + 20,
        "SingleAgentEnvRunner._increase_sampled_metrics",
        rllib.count_sampled,
    )
    check(
        metrics.peek(EPISODE_RETURN_MAX) == 12345.0,
        "SingleAgentEnvRunner._log_episode_metrics",
        rllib.log_episode_metrics,
    )


def test_env_runner_weights_seq_no_is_its_state_version(env_runner):
    check_weights_seq_no_is_in_the_state(
        env_runner, "EnvRunner", 5, lambda: env_runner.get_state(components=COMPONENT_RL_MODULE)
    )


def test_exploration_forward_is_what_forward_exploration_runs(env_runner):
    module = env_runner.module
    require(module, "_forward_exploration", rllib.exploration_forward)
    batch = {Columns.OBS: torch.zeros(2, 4)}
    module.eval()
    with torch.no_grad():
        public = module.forward_exploration(batch)[Columns.ACTION_DIST_INPUTS]
        private = rllib.exploration_forward(module)(batch)[Columns.ACTION_DIST_INPUTS]
    check(torch.equal(public, private), "RLModule._forward_exploration", rllib.exploration_forward)


def test_forward_train_is_still_rllibs_override_hook():
    # Not a seam (the TP module overrides it as RLlib's docs ask), but the TP head hangs on it.
    assert "_forward_train" in inspect.getsource(RLModule.forward_train), (
        f"ray {ray.__version__}: RLModule.forward_train no longer calls _forward_train, which "
        "rl_tp.tp.module.TerminalPredictionModuleMixin overrides to add the TP head"
    )


# ---- RLlib: EnvRunnerGroup and Algorithm (one real A3C) ------------------------------------


@pytest.fixture(scope="module")
def a3c(ray_session):
    algo = (
        A3CConfig()
        .environment("CartPole-v1")
        .env_runners(num_env_runners=1)
        .rl_module(model_config={"fcnet_hiddens": [8]})
        .fault_tolerance(restart_failed_env_runners=True)
        .build_algo()
    )
    yield algo
    algo.stop()


def test_env_runner_actor_and_health_flags(a3c):
    group = a3c.env_runner_group
    manager = require(group, "_worker_manager", rllib.env_runner_actor)
    require(manager, "actors", rllib.env_runner_actor)
    require(manager, "set_actor_state", rllib.mark_env_runner_unhealthy)
    actor = rllib.env_runner_actor(group, 1)
    check(
        ray.get(actor.ping.remote()) == "pong",
        "FaultTolerantActorManager.actors()[worker_index]",
        rllib.env_runner_actor,
    )
    rllib.mark_env_runner_unhealthy(group, 1)
    check(
        group.healthy_env_runner_ids() == [],
        "FaultTolerantActorManager.set_actor_state",
        rllib.mark_env_runner_unhealthy,
    )
    assert a3c.restore_env_runners(group) == [1]
    assert group.healthy_env_runner_ids() == [1]


def test_restored_env_runners_are_counted_where_rllib_counts_them(a3c):
    counters = require(a3c, "_counters", rllib.count_restored_env_runners)
    before = counters[rllib.RESTORED_COUNTER]
    rllib.count_restored_env_runners(a3c, 2)
    source = inspect.getsource(Algorithm.restore_env_runners).replace('"', "'")
    rllib_counts_there = repr(rllib.RESTORED_COUNTER) in source
    check(
        a3c._counters[rllib.RESTORED_COUNTER] == before + 2 and rllib_counts_there,
        f"Algorithm._counters[{rllib.RESTORED_COUNTER!r}] (where restore_env_runners counts)",
        rllib.count_restored_env_runners,
    )


# ---- Tune ------------------------------------------------------------------------------------


def test_logger_callback_restores_a_trial_file_from_storage():
    restore = require(LoggerCallback, "_restore_from_remote", tune.restore_trial_file)
    check(
        list(inspect.signature(restore).parameters) == ["self", "file_name", "trial"],
        "LoggerCallback._restore_from_remote(file_name, trial)",
        tune.restore_trial_file,
    )


def test_tune_adds_no_second_csv_logger_beside_ours():
    from ray.tune.utils.callback import _create_default_callbacks

    callbacks = _create_default_callbacks([ResumableCSVLoggerCallback()])
    assert sum(isinstance(c, CSVLoggerCallback) for c in callbacks) == 1, (
        f"ray {ray.__version__}: Tune adds its own CSVLoggerCallback beside rl_tp's ResumableCSVLoggerCallback; "
        "both would write progress.csv (rl_tp/recording/progress_csv.py)"
    )


def test_tunes_graceful_stop_is_its_sigusr1_handler_and_leaves_sigint_when_switched_off(monkeypatch):
    from ray.tune import tune as tune_run

    catching = require(tune_run, "_setup_signal_catching", tune.graceful_stop_handler)
    saved = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGUSR1)}
    try:
        signal.signal(signal.SIGUSR1, signal.SIG_DFL)
        assert tune.graceful_stop_handler() is None  # no Tune run has started in this process
        monkeypatch.setenv("TUNE_DISABLE_SIGINT_HANDLER", "1")
        ours = signal.getsignal(signal.SIGINT)
        stopped = catching()
        stop = tune.graceful_stop_handler()
        check(
            stop is not None and signal.getsignal(signal.SIGINT) is ours,
            "ray.tune.tune._setup_signal_catching (its SIGUSR1 handler, and SIGINT left alone when switched off)",
            tune.graceful_stop_handler,
        )
        stop(signal.SIGINT, None)
        check(stopped.is_set(), "the interrupted event Tune's SIGUSR1 handler sets", tune.graceful_stop_handler)
    finally:
        for number, handler in saved.items():
            signal.signal(number, handler)


# ---- Ray core --------------------------------------------------------------------------------


def test_token_auth_check():
    private = "ray._private.authentication.authentication_utils.is_token_auth_enabled"
    try:
        enabled = ray_core.token_auth_enabled()
    except (ImportError, AttributeError) as error:
        pytest.fail(f"{gone(private, ray_core.token_auth_enabled)}: {error}")
    check(isinstance(enabled, bool), private, ray_core.token_auth_enabled)


def test_worker_output_printer_can_be_wrapped():
    from ray._private import worker
    from ray._private.ray_logging import global_worker_stdstream_dispatcher as dispatcher

    require(dispatcher, "_lock", ray_core.wrap_worker_print_handler)
    require(dispatcher, "handlers", ray_core.wrap_worker_print_handler)
    check(
        f'"{ray_core.PRINT_HANDLER}"' in inspect.getsource(worker),
        f"the driver's {ray_core.PRINT_HANDLER!r} printer of worker output",
        ray_core.wrap_worker_print_handler,
    )
    printed = []
    registered = dispatcher.handlers
    dispatcher.handlers = [(ray_core.PRINT_HANDLER, printed.append)]  # This test's printer stands in for Ray's.
    try:
        assert ray_core.wrap_worker_print_handler(lambda print_batch: lambda data: print_batch({**data, "seen": True}))
        assert not ray_core.wrap_worker_print_handler(lambda print_batch: print_batch)  # Already wrapped: left alone.
        dispatcher.emit({"lines": ["x"]})
    finally:
        dispatcher.handlers = registered
    check(
        printed == [{"lines": ["x"], "seen": True}],
        "WorkerStandardStreamDispatcher.handlers",
        ray_core.wrap_worker_print_handler,
    )


@pytest.mark.parametrize("name", [ray_core.DEPRECATION_LOGGER, ray_core.CHECKPOINT_LOGGER])
def test_quieted_loggers_still_exist(name):
    message = f"ray {ray.__version__}: no logger {name} any more; rl_tp/_quiet.py filters it (rl_tp._seams.ray_core)"
    try:
        module = importlib.import_module(name)
    except ImportError:
        pytest.fail(message)
    loggers = [value for value in vars(module).values() if isinstance(value, logging.Logger)]
    assert any(logger.name == name for logger in loggers), message
