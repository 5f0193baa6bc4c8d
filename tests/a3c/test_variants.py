"""A3C with an LSTM network and with a Gaussian policy on a Box-action environment."""

import numpy as np
import pytest
import tree
from ray.rllib.core.columns import Columns
from ray.rllib.core.distribution.torch.torch_distribution import TorchDiagGaussian

from rl_tp.algorithms import A3CConfig
from tests.waiting import metric, train_until


def _central_module(algo):
    return (
        algo.learner_group.foreach_learner(lambda learner: learner.module["default_policy"]).result_or_errors[0].get()
    )


def _updated(results: list) -> bool:
    """The latest result reports an applied update and its losses (a loaded machine may apply none in an iteration)."""
    latest = results[-1]
    return metric(latest, "a3c/num_updates_lifetime", 0) > 0 and bool(metric(latest, "learners/default_policy"))


def _finite_losses(result) -> bool:
    stats = result["learners"]["default_policy"]
    return all(np.isfinite(stats[key]) for key in ("policy_loss", "vf_loss", "entropy"))


@pytest.mark.parametrize("num_envs", [1, 4])
def test_lstm_variant_trains(ray_session, cartpole_config, num_envs):
    config = (
        cartpole_config(seconds_per_iteration=1.0)
        .rl_module(model_config={"fcnet_hiddens": [16], "use_lstm": True, "lstm_cell_size": 16, "max_seq_len": 20})
        .env_runners(num_envs_per_env_runner=num_envs)
    )

    def _start_states_of_continued_chunks(env_runner):
        # Defined here so Ray ships it to the worker by value.
        norms = []
        for _ in range(5):
            for episode in env_runner.sample_rollout()[0]:
                if episode.t_started > 0:
                    state = episode.get_extra_model_outputs(
                        key=Columns.STATE_OUT, indices=-1, neg_index_as_lookback=True
                    )
                    norms.append(float(sum(np.abs(leaf).sum() for leaf in tree.flatten(state))))
        return norms

    algo = config.build_algo()
    try:
        result = train_until(algo, _updated)[-1]
        assert _central_module(algo).is_stateful()
        # The LSTM state carries across rollouts within each env's episode: a chunk that
        # continues an episode starts from the previous rollout's last state, not zeros.
        (states,) = algo.env_runner_group.foreach_env_runner(
            _start_states_of_continued_chunks, remote_worker_ids=[1], local_env_runner=False
        )
        assert states and min(states) > 0
        assert result["a3c"]["num_updates_lifetime"] > 0
        assert _finite_losses(result)
    finally:
        algo.stop()


def test_continuous_actions_use_a_gaussian_policy(ray_session):
    config = (
        A3CConfig()
        .environment("Pendulum-v1")
        .env_runners(num_env_runners=2)
        .rl_module(model_config={"fcnet_hiddens": [32, 32]})
        .reporting(min_time_s_per_iteration=1.0)
        .debugging(seed=0)
    )
    algo = config.build_algo()
    try:
        result = train_until(algo, _updated)[-1]
        assert _central_module(algo).get_train_action_dist_cls() is TorchDiagGaussian
        assert result["a3c"]["num_updates_lifetime"] > 0
        assert _finite_losses(result)
    finally:
        algo.stop()
