"""IMPALA-TP, APPO-TP and PPO-TP train on CartPole on 2 CPUs with real Ray and RLlib."""

import pytest
import ray
from ray.rllib.algorithms.appo import APPOConfig
from ray.rllib.algorithms.impala import IMPALAConfig
from ray.rllib.algorithms.ppo import PPOConfig

from rl_tp import with_terminal_prediction

pytestmark = pytest.mark.usefixtures("ray_session")

TP_METRICS = ("tp_loss", "tp_prediction_mean", "tp_target_mean", "tp_episode_len_mean", "tp_prediction_target_corr")
# (EnvRunners, Learner actors) that fit 2 CPUs: IMPALA keeps its default remote Learner.
RESOURCES = {IMPALAConfig: (1, 1), APPOConfig: (2, 0), PPOConfig: (2, 0)}


def _config(config_class):
    num_env_runners, num_learners = RESOURCES[config_class]
    config = (
        config_class()
        .environment("CartPole-v1")
        .env_runners(num_env_runners=num_env_runners, rollout_fragment_length=50)
        .learners(num_learners=num_learners)
        # RLlib's episode_len_mean covers the episodes of the latest iteration (at most
        # 100 per EnvRunner): sample enough steps per iteration (~130 CartPole
        # episodes) that it and the tracker's last-100 window see nearly the same episodes.
        .reporting(
            min_time_s_per_iteration=1,
            min_sample_timesteps_per_iteration=3000,
            metrics_num_episodes_for_smoothing=100 // num_env_runners,
        )
        .debugging(seed=1)
        # A small learning rate keeps episode lengths stationary over these few
        # iterations, so RLlib's per-iteration smoothing and the tracker's last-100
        # window describe the same episodes.
        .training(lr=1e-5)
    )
    if config_class is PPOConfig:
        return config.training(train_batch_size=3000, minibatch_size=1000, num_epochs=1)
    return config.training(train_batch_size=500)


@pytest.mark.parametrize("config_class", [IMPALAConfig, APPOConfig, PPOConfig], ids=["impala", "appo", "ppo"])
def test_tp_trains_reports_metrics_and_n_matches_rllib(config_class):
    algo = with_terminal_prediction(_config(config_class), tp_coeff=0.5).build_algo()
    try:
        # Asynchronous learners report their first results an iteration or two late.
        for _ in range(8):
            result = algo.train()
            learner = result.get("learners", {}).get("default_policy", {})
            if "tp_episode_len_mean" in learner and "tp_prediction_target_corr" in learner:
                break
        for key in TP_METRICS:
            assert key in learner, key
        assert 0.0 <= learner["tp_prediction_mean"] <= 1.0
        assert 0.0 < learner["tp_target_mean"] <= 1.0
        assert learner["tp_loss"] > 0.0
        n = ray.get(algo._rl_tp_tracker.mean.remote())
        rllib_len = result["env_runners"]["episode_len_mean"]
        assert n == pytest.approx(rllib_len, rel=0.10)
    finally:
        algo.stop()


def test_zero_coeff_logs_no_tp_metrics():
    algo = with_terminal_prediction(_config(PPOConfig), tp_coeff=0.0).build_algo()
    try:
        result = algo.train()
        assert not any(key.startswith("tp_") for key in result["learners"]["default_policy"])
        assert result["env_runners"]["num_episodes"] > 0
    finally:
        algo.stop()
