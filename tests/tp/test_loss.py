"""The TP loss: `tp_coeff = 0` is the base loss bit for bit; TP's gradient reaches the trunk only."""

import copy

import numpy as np
import pytest
import torch
from ray.rllib.algorithms.appo import APPOConfig
from ray.rllib.algorithms.impala import IMPALAConfig
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.columns import Columns
from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

from rl_tp import with_terminal_prediction
from rl_tp._seams.rllib import learner_connector
from rl_tp.tp.columns import TP_MASK, TP_PREDICTIONS, TP_TARGETS
from rl_tp.tp.loss import TPStatistics, tp_loss
from rl_tp.tp.units import PAPER_T_MAX
from tests.tp.helpers import StepCounterEnv

MODULE_ID = "default_policy"
ENV_CONFIG = {"length": 9}


def _base_config(config_class):
    return (
        config_class()
        .environment(StepCounterEnv, env_config=ENV_CONFIG)
        .env_runners(num_env_runners=0, rollout_fragment_length=8)
        .training(train_batch_size=32)
        .rl_module(model_config={"vf_share_layers": True, "fcnet_hiddens": [16, 16]})
        .debugging(seed=7)
    )


def _episodes(config):
    env_runner = SingleAgentEnvRunner(config=config)
    episodes = []
    for _ in range(4):
        episodes.extend(env_runner.sample(num_timesteps=8))
    env_runner.stop()
    return episodes


def _batch_and_loss(learner, episodes, mean_length=9.0):
    if hasattr(learner, "fix_mean_episode_length"):  # A TP learner (the baseline's has no TP targets).
        learner.fix_mean_episode_length(mean_length)
    batch = learner_connector(learner)(
        rl_module=learner.module, batch={}, episodes=copy.deepcopy(episodes), shared_data={}, metrics=learner.metrics
    )[MODULE_ID]
    module = learner.module[MODULE_ID]
    fwd_out = module.forward_train(batch)
    config = learner.config.get_config_for_module(MODULE_ID)
    loss = learner.compute_loss_for_module(module_id=MODULE_ID, config=config, batch=batch, fwd_out=fwd_out)
    return batch, fwd_out, loss


def _learner(config):
    torch.manual_seed(7)
    return config.build_learner(env=StepCounterEnv(ENV_CONFIG))


@pytest.mark.parametrize("config_class", [PPOConfig, IMPALAConfig, APPOConfig], ids=["ppo", "impala", "appo"])
def test_zero_coeff_is_the_base_loss_bit_for_bit(config_class):
    base_config = _base_config(config_class)
    episodes = _episodes(base_config)
    base_learner = _learner(base_config)
    tp_learner = _learner(with_terminal_prediction(base_config, tp_coeff=0.0))

    # The TP head is drawn from a forked RNG: every base parameter is identical.
    tp_state = tp_learner.module[MODULE_ID].state_dict()
    for name, value in base_learner.module[MODULE_ID].state_dict().items():
        assert torch.equal(value, tp_state[name]), name
    assert any(name.startswith("tp_head") for name in tp_state)

    _, _, base_loss = _batch_and_loss(base_learner, episodes)
    _, _, tp_loss = _batch_and_loss(tp_learner, episodes)
    assert torch.equal(base_loss, tp_loss)
    assert base_loss.item() != 0.0


def test_positive_coeff_adds_lambda_in_the_papers_units_times_tp_loss():
    # PPO's loss is a mean over the batch: lambda_TP = 0.75 weighs the TP MSE 0.75 / 20, the balance
    # the paper's summed 20-step A3C loss gave it.
    base_config = _base_config(PPOConfig)
    episodes = _episodes(base_config)
    zero_learner = _learner(with_terminal_prediction(base_config, tp_coeff=0.0))
    tp_learner = _learner(with_terminal_prediction(base_config, tp_coeff=0.75))
    _, _, zero_loss = _batch_and_loss(zero_learner, episodes)
    batch, fwd_out, total = _batch_and_loss(tp_learner, episodes)
    mask = batch[TP_MASK] * batch[Columns.LOSS_MASK].float()
    loss = tp_loss(fwd_out[TP_PREDICTIONS], batch[TP_TARGETS], mask)
    assert loss.item() > 0
    assert PAPER_T_MAX == 20
    torch.testing.assert_close(total, zero_loss + 0.75 / 20 * loss)
    statistics = TPStatistics()
    statistics.observe(fwd_out[TP_PREDICTIONS], batch[TP_TARGETS], mask, loss)
    statistics.end_update()
    assert 0.0 <= statistics.summarise()["tp_prediction_mean"] <= 1.0


def test_tp_gradient_reaches_trunk_and_not_policy_or_value_heads():
    config = with_terminal_prediction(_base_config(PPOConfig), tp_coeff=0.5)
    learner = _learner(config)
    batch, fwd_out, _ = _batch_and_loss(learner, _episodes(config))
    module = learner.module[MODULE_ID]
    module.zero_grad(set_to_none=True)
    mask = batch[TP_MASK] * batch[Columns.LOSS_MASK].float()
    tp_loss(fwd_out[TP_PREDICTIONS], batch[TP_TARGETS], mask).backward()

    def grad_norm(prefix):
        grads = [p.grad for name, p in module.named_parameters() if name.startswith(prefix)]
        assert grads, prefix
        return sum(0.0 if g is None else g.abs().sum().item() for g in grads)

    assert grad_norm("encoder") > 0
    assert grad_norm("tp_head") > 0
    assert grad_norm("pi") == 0
    assert grad_norm("vf") == 0


def test_tp_loss_is_masked_mean_squared_error():
    predictions = torch.tensor([0.5, 0.2, 0.9, 0.1])
    targets = torch.tensor([0.0, 0.2, 0.4, 1.0])
    mask = torch.tensor([1.0, 1.0, 1.0, 0.0])
    loss = tp_loss(predictions, targets, mask)
    assert loss.item() == pytest.approx((0.25 + 0.0 + 0.25) / 3)
    statistics = TPStatistics()
    statistics.observe(predictions, targets, mask, loss)
    statistics.end_update()
    stats = statistics.summarise()
    assert stats["tp_loss"] == pytest.approx(loss.item())
    assert stats["tp_valid_fraction"] == pytest.approx(0.75)
    assert stats["tp_prediction_target_corr"] == pytest.approx(
        np.corrcoef([0.5, 0.2, 0.9], [0.0, 0.2, 0.4])[0, 1], abs=1e-5
    )
    assert statistics.summarise() is None  # Nothing new since the last update.
    empty = tp_loss(predictions, targets, torch.zeros(4))
    empty_statistics = TPStatistics()
    empty_statistics.observe(predictions, targets, torch.zeros(4), empty)
    empty_statistics.end_update()
    assert empty.item() == 0.0 and "tp_prediction_target_corr" not in empty_statistics.summarise()


def test_tp_correlation_pools_the_last_window_of_updates():
    statistics = TPStatistics(window=2)
    batches = [([0.1, 0.2], [0.0, 0.3]), ([0.5, 0.4], [0.6, 0.2]), ([0.9, 0.7], [0.8, 1.0])]
    for predictions, targets in batches:
        p, t = torch.tensor(predictions), torch.tensor(targets)
        statistics.observe(p, t, torch.ones(2), tp_loss(p, t, torch.ones(2)))
        statistics.end_update()
        stats = statistics.summarise()
    # The last two updates' four valid steps, pooled.
    expected = np.corrcoef([0.5, 0.4, 0.9, 0.7], [0.6, 0.2, 0.8, 1.0])[0, 1]
    assert stats["tp_prediction_target_corr"] == pytest.approx(expected, abs=1e-6)


def test_tp_summary_taken_after_several_updates_is_that_of_the_latest_with_every_update_in_the_window():
    # An A3C worker summarises only when it reports its metrics: the updates in between still count.
    deferred, eager = TPStatistics(window=2), TPStatistics(window=2)
    batches = [([0.1, 0.2], [0.0, 0.3]), ([0.5, 0.4], [0.6, 0.2]), ([0.9, 0.7], [0.8, 1.0])]
    for predictions, targets in batches:
        p, t = torch.tensor(predictions), torch.tensor(targets)
        for statistics in (deferred, eager):
            statistics.observe(p, t, torch.ones(2), tp_loss(p, t, torch.ones(2)))
            statistics.end_update()
        eager_stats = eager.summarise()
    deferred_stats = deferred.summarise()
    assert deferred_stats == pytest.approx(eager_stats)
    assert deferred_stats["tp_loss"] == pytest.approx(((0.9 - 0.8) ** 2 + (0.7 - 1.0) ** 2) / 2)
    assert deferred_stats["tp_prediction_mean"] == pytest.approx(0.8)
    assert deferred.summarise() is None  # Nothing new since.
    deferred.end_update()  # No minibatch since the last update: nothing to close.
    assert deferred.summarise() is None


def test_tp_correlation_is_absent_while_the_predictions_do_not_vary():
    statistics = TPStatistics(window=3)
    for targets in ([0.1, 0.2, 0.3], [0.4, 0.5, 0.6]):
        p, t = torch.full((3,), 0.62), torch.tensor(targets)
        statistics.observe(p, t, torch.ones(3), tp_loss(p, t, torch.ones(3)))
        statistics.end_update()
        stats = statistics.summarise()
        assert "tp_prediction_target_corr" not in stats  # A constant head has no correlation, not a rounding one.
    assert stats["tp_prediction_mean"] == pytest.approx(0.62)
    assert stats["tp_target_mean"] == pytest.approx(0.5)
    p, t = torch.tensor([0.1, 0.5, 0.9]), torch.tensor([0.9, 0.5, 0.1])
    statistics.observe(p, t, torch.ones(3), tp_loss(p, t, torch.ones(3)))
    statistics.end_update()
    # Pooled over the window: the constant updates' steps count too.
    expected = np.corrcoef([0.62] * 6 + [0.1, 0.5, 0.9], [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.9, 0.5, 0.1])[0, 1]
    assert statistics.summarise()["tp_prediction_target_corr"] == pytest.approx(expected, abs=1e-6)  # float32 inputs
