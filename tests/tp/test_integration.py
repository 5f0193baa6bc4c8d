"""IMPALA-TP, APPO-TP and PPO-TP train on CartPole on 2 CPUs with real Ray and RLlib."""

import pytest
import ray
from ray.rllib.algorithms.appo import APPOConfig
from ray.rllib.algorithms.impala import IMPALAConfig
from ray.rllib.algorithms.ppo import PPOConfig

from rl_tp import with_terminal_prediction
from tests.waiting import train_until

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
        # Enough steps per iteration (~130 CartPole episodes) that RLlib's smoothed
        # episode_len_mean (its default window of 100 episodes, split over the
        # EnvRunners) and the tracker's last-100 window describe nearly the same episodes.
        .reporting(min_time_s_per_iteration=1, min_sample_timesteps_per_iteration=3000)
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
        def learner_stats(result):
            return result.get("learners", {}).get("default_policy", {})

        result = train_until(
            algo,
            lambda results: {"tp_episode_len_mean", "tp_prediction_target_corr"} <= set(learner_stats(results[-1])),
        )[-1]
        learner = learner_stats(result)
        for key in TP_METRICS:
            assert key in learner, key
        assert 0.0 <= learner["tp_prediction_mean"] <= 1.0
        assert 0.0 < learner["tp_target_mean"] <= 1.0
        assert learner["tp_loss"] > 0.0
        tracker = algo._rl_tp_tracker
        # The tracker saw the episodes RLlib counted (IMPALA and APPO collect EnvRunner
        # metrics asynchronously, so the two counts may be one sample() call apart) ...
        episodes = result["env_runners"]["num_episodes_lifetime"]
        assert ray.get(tracker.num_reported.remote()) == pytest.approx(episodes, rel=0.05)
        # ... and its N is the mean of the last 100 of them. RLlib's episode_len_mean is a
        # "mean of means" over its parallel and per-sample reductions (see the docstring of
        # ray.rllib.utils.metrics.stats.mean.MeanStats), measured 5-12% above the true mean
        # of the same episodes here, so the two agree within 15% rather than exactly.
        n = ray.get(tracker.mean.remote())
        assert n == pytest.approx(result["env_runners"]["episode_len_mean"], rel=0.15)
    finally:
        algo.stop()


def test_zero_coeff_logs_no_tp_metrics():
    # Sampling in the driver's own EnvRunner: whether TP's metrics appear does not depend on where it samples.
    config = _config(PPOConfig).env_runners(num_env_runners=0)
    algo = with_terminal_prediction(config, tp_coeff=0.0).build_algo()
    try:
        result = algo.train()
        assert not any(key.startswith("tp_") for key in result["learners"]["default_policy"])
        assert result["env_runners"]["num_episodes"] > 0
    finally:
        algo.stop()
