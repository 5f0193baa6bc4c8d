"""A3C(-TP) checkpoints and restores (also under Tune) and survives a worker crash."""

import pickle
from pathlib import Path

import numpy as np
import pytest
import ray
from ray import tune
from ray.rllib.algorithms.algorithm import Algorithm

import rl_tp
from rl_tp._seams.rllib import env_runner_actor
from rl_tp.algorithms import A3C
from rl_tp.tp.learner import TRACKER_STATE_KEY
from tests.waiting import train_until


def _central(algo):
    return algo.learner_group.foreach_learner(lambda learner: learner).result_or_errors[0].get()


def _weights(algo):
    return {name: p.detach().numpy().copy() for name, p in _central(algo).named_parameters()}


@pytest.mark.parametrize("num_envs", [1, 4])
def test_a3c_tp_checkpoint_restores_and_training_continues(ray_session, cartpole_config, tmp_path, num_envs):
    # One worker: what is saved and restored (weights, their version, the tracker's window) is the
    # central learner's, whatever the number of workers; each one more is a process start per build.
    config = cartpole_config(seconds_per_iteration=1.0).env_runners(num_env_runners=1, num_envs_per_env_runner=num_envs)
    algo = rl_tp.with_terminal_prediction(config, tp_coeff=0.5).build_algo()
    try:
        # Save once the tracker holds completed episodes (its actor starts asynchronously) and an
        # update has been applied: RLlib's `Learner.set_state` keeps a Learner's own weights version
        # when the checkpoint's is 0, so a checkpoint from before any update cannot show the rollback.
        saved = train_until(
            algo,
            lambda _: ray.get(algo._rl_tp_tracker.num_reported.remote()) > 0 and _central(algo).weights_version > 0,
        )[-1]
        path = algo.save(str(tmp_path / "ckpt")).checkpoint.path
        saved_weights, saved_version = _weights(algo), _central(algo).weights_version
    finally:
        algo.stop()

    restored = Algorithm.from_checkpoint(path)
    try:
        assert isinstance(restored, A3C)
        assert _central(restored).weights_version == saved_version
        for name, value in _weights(restored).items():
            np.testing.assert_array_equal(value, saved_weights[name])
        # The TP tracker's window came back with the learner state. (Read from the
        # checkpoint: workers keep reporting episodes after `train()` returns.)
        with open(Path(path) / "learner_group" / "learner" / "state.pkl", "rb") as f:
            tracker_state = pickle.load(f)[TRACKER_STATE_KEY]
        assert tracker_state["total_reported"] > 0
        assert ray.get(restored._rl_tp_tracker.get_state.remote()) == tracker_state
        # Train until an update lands: on a loaded machine one 1 s iteration may hold none.
        result = train_until(restored, lambda _: _central(restored).weights_version > saved_version)[-1]
        assert result["num_env_steps_sampled_lifetime"] > saved["num_env_steps_sampled_lifetime"]
        assert _central(restored).weights_version > saved_version
        assert np.isfinite(result["learners"]["default_policy"]["tp_loss"])
        # `restore` on a running algorithm rolls the weights back and training goes on from there.
        restored.restore(path)
        assert _central(restored).weights_version == saved_version
        for name, value in _weights(restored).items():
            np.testing.assert_array_equal(value, saved_weights[name])
        train_until(restored, lambda _: _central(restored).weights_version > saved_version)
        assert _central(restored).weights_version > saved_version
    finally:
        restored.stop()


@pytest.mark.parametrize("num_envs", [1, 4])
def test_worker_crash_is_survived_and_the_restarted_worker_gets_current_weights(ray_session, cartpole_config, num_envs):
    algo = cartpole_config(seconds_per_iteration=2.0).env_runners(num_envs_per_env_runner=num_envs).build_algo()
    try:
        algo.train()
        crash_version = _central(algo).weights_version
        ray.kill(env_runner_actor(algo.env_runner_group, 1), no_restart=False)

        # Training goes on with worker 2 while Ray restarts worker 1 (which takes seconds).
        def restarted_updates(result):
            # Worker 1's rollouts on weights newer than the crash come from the restarted
            # actor (a fresh actor that got no weights would report version 0).
            return [u for u in result["a3c"]["updates"] if u[0] == 1 and u[1] > crash_version]

        results = train_until(algo, lambda results: restarted_updates(results[-1]))
        after = restarted_updates(results[-1])
        assert algo.env_runner_group.num_healthy_remote_env_runners() == 2
        assert any(u[0] == 2 for r in results for u in r["a3c"]["updates"])
        assert after, "the restarted worker was not put back to work"
        assert results[-1]["a3c"]["updates_per_s"] > 0
    finally:
        algo.stop()


@pytest.mark.parametrize("update_path", ["central", "hogwild"])
def test_a3c_trains_checkpoints_and_restores_under_tune(ray_session, cartpole_config, tmp_path, update_path):
    # Tune reserves a CPU for the trial's driver (and central learner); one worker on the other CPU.
    config = cartpole_config(seconds_per_iteration=1.0).env_runners(num_env_runners=1).training(update_path=update_path)
    tuner = tune.Tuner(
        A3C,
        param_space=config,
        run_config=tune.RunConfig(
            storage_path=str(tmp_path),
            stop={"training_iteration": 2},
            checkpoint_config=tune.CheckpointConfig(checkpoint_at_end=True),
            verbose=0,
        ),
    )
    result = tuner.fit()[0]
    assert result.error is None
    assert result.metrics["num_env_steps_sampled_lifetime"] > 0
    assert "env_steps_per_s" in result.metrics["a3c"]
    algo = Algorithm.from_checkpoint(result.checkpoint.path)
    try:
        assert algo.train()["num_env_steps_sampled_lifetime"] > result.metrics["num_env_steps_sampled_lifetime"]
    finally:
        algo.stop()
