"""The A3C loss, returns and one optimizer step, checked against numbers computed by hand."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from ray.rllib.core import DEFAULT_MODULE_ID
from ray.rllib.core.columns import Columns
from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from ray.rllib.env.single_agent_episode import SingleAgentEpisode

from rl_tp.algorithms import A3CConfig
from rl_tp.algorithms.a3c.learner import A3CTorchLearner, a3c_loss_terms
from rl_tp.algorithms.a3c.returns import affine_returns_for_elongated_chunks, bootstrap_slot_indices, n_step_returns

GAMMA = 0.9
OBS_SPACE = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
ACT_SPACE = gym.spaces.Discrete(2)


def test_n_step_returns_bootstrap_and_terminal():
    # R_1 = 2 + 0.9 * 3 = 4.7 and R_0 = 1 + 0.9 * 4.7 = 5.23 with V(s_T) = 3.
    np.testing.assert_allclose(n_step_returns(np.array([1.0, 2.0]), 3.0, GAMMA), [5.23, 4.7], rtol=1e-6)
    # After a terminal step the bootstrap is zero: R_1 = 2, R_0 = 1 + 0.9 * 2.
    np.testing.assert_allclose(n_step_returns(np.array([1.0, 2.0]), 0.0, GAMMA), [2.8, 2.0], rtol=1e-6)


def test_affine_returns_use_the_right_bootstrap_per_chunk():
    # Chunk A (truncated): rewards 1, 2 then its bootstrap slot with V = 10.
    # Chunk B (terminated after reward 5): slot value 7 must be ignored.
    rewards = np.array([1.0, 2.0, 0.0, 5.0, 0.0])
    values = np.array([0.0, 0.0, 10.0, 0.0, 7.0])
    terminateds = np.array([False, False, False, True, False])
    # Returns are G + d * V(slot), each step reading its own chunk's slot.
    sums, discounts = affine_returns_for_elongated_chunks(rewards, terminateds, [3, 2], GAMMA)
    returns = sums + discounts * values[bootstrap_slot_indices([3, 2])]
    np.testing.assert_allclose(returns, [1 + 0.9 * (2 + 0.9 * 10), 2 + 0.9 * 10, 10.0, 5.0, 7.0], rtol=1e-6)


def test_bootstrap_slots_of_zero_padded_recurrent_batches():
    # Chunks of 3 and 5 steps padded to rows of 4: slots at flat positions 2 and 4 + 4 = 8.
    np.testing.assert_array_equal(bootstrap_slot_indices([3, 5], max_seq_len=4), [2, 2, 2, 8, 8, 8, 8, 8])
    np.testing.assert_array_equal(bootstrap_slot_indices([3, 5]), [2, 2, 2, 7, 7, 7, 7, 7])


def test_loss_terms_by_hand():
    logp = torch.tensor([math.log(0.5), math.log(0.2), 123.0, math.log(0.4)])
    entropy = torch.tensor([0.6, 0.4, 99.0, 0.2])
    values = torch.tensor([1.0, 2.0, 50.0, 0.0])
    targets = torch.tensor([3.0, 1.5, 0.0, 1.0])
    mask = torch.tensor([True, True, False, True])  # the third step is a bootstrap slot
    # Advantages: 3 - 1 = 2, 1.5 - 2 = -0.5 and 1 - 0 = 1.
    policy_sum = -(math.log(0.5) * 2 + math.log(0.2) * -0.5 + math.log(0.4) * 1)
    squares_sum = 2.0**2 + 0.5**2 + 1.0**2
    # The paper's reduction: sums over the steps, averaged over K = 2 envs; value 0.5 * A^2.
    summed = a3c_loss_terms(logp, entropy, values, targets, mask, reduction="sum", num_envs=2)
    assert summed["policy_loss"].item() == pytest.approx(policy_sum / 2)
    assert summed["vf_loss"].item() == pytest.approx(0.5 * squares_sum / 2)
    assert summed["entropy"].item() == pytest.approx(1.2 / 2)
    assert summed["advantage_mean"].item() == pytest.approx(2.5 / 3)
    # All means over the three valid steps; value A^2.
    means = a3c_loss_terms(logp, entropy, values, targets, mask, reduction="mean", num_envs=2)
    assert means["policy_loss"].item() == pytest.approx(policy_sum / 3)
    assert means["vf_loss"].item() == pytest.approx(squares_sum / 3)
    assert means["entropy"].item() == pytest.approx(1.2 / 3)
    assert means["advantage_mean"].item() == pytest.approx(2.5 / 3)
    with pytest.raises(ValueError, match=r"loss_reduction must be one of \('sum', 'mean'\), got 'median'"):
        a3c_loss_terms(logp, entropy, values, targets, mask, reduction="median")


def test_unknown_loss_reduction_is_rejected_by_the_config():
    with pytest.raises(ValueError, match="loss_reduction must be one of"):
        A3CConfig().environment("CartPole-v1").training(loss_reduction="median").validate()


def test_advantages_are_constants_for_the_policy_gradient():
    values = torch.tensor([1.0, 2.0], requires_grad=True)
    logp = torch.tensor([-0.7, -0.2], requires_grad=True)
    terms = a3c_loss_terms(logp, torch.zeros(2), values, torch.tensor([3.0, 1.0]), torch.ones(2, dtype=torch.bool))
    (grad,) = torch.autograd.grad(terms["policy_loss"], values, allow_unused=True, materialize_grads=True)
    assert torch.count_nonzero(grad) == 0


def _learner(**training) -> A3CTorchLearner:
    config = (
        A3CConfig()
        .environment(observation_space=OBS_SPACE, action_space=ACT_SPACE)
        .rl_module(model_config={"fcnet_hiddens": [8]})
        .training(**{"gamma": GAMMA, "grad_clip": None, **training})
    )
    learner = A3CTorchLearner(
        config=config, module_spec=config.get_multi_rl_module_spec(spaces={DEFAULT_MODULE_ID: (OBS_SPACE, ACT_SPACE)})
    )
    learner.build()
    return learner


def _two_step_rollout() -> SingleAgentEpisode:
    return SingleAgentEpisode(
        observations=[
            np.array([0.1, -0.2, 0.3], np.float32),
            np.array([0.5, 0.0, -0.4], np.float32),
            np.array([-0.3, 0.2, 0.9], np.float32),
        ],
        actions=[1, 0],
        rewards=[1.0, 0.5],
        observation_space=OBS_SPACE,
        action_space=ACT_SPACE,
        len_lookback_buffer=0,
    ).to_numpy()


def test_one_gradient_step_on_a_two_step_rollout_matches_hand_computation():
    worker = _learner()
    central = _learner()
    central.module.set_state(worker.module.get_state())
    module = worker.module[DEFAULT_MODULE_ID]
    before = {name: p.detach().clone() for name, p in central.named_parameters()}

    # By hand: not terminated, so R_1 = r_1 + gamma * V(s_2) and R_0 = r_0 + gamma * R_1.
    obs = torch.tensor(np.stack(_two_step_rollout().get_observations()))
    out = module.forward_train({Columns.OBS: obs})
    values = module.compute_values({Columns.OBS: obs}, embeddings=out[Columns.EMBEDDINGS])
    logits = out[Columns.ACTION_DIST_INPUTS][:2]
    v0, v1, v2 = values.detach().tolist()
    r1 = 0.5 + GAMMA * v2
    r0 = 1.0 + GAMMA * r1
    adv = torch.tensor([r0 - v0, r1 - v1])
    logp = torch.log_softmax(logits, -1)[torch.arange(2), torch.tensor([1, 0])]
    entropy = -(torch.softmax(logits, -1) * torch.log_softmax(logits, -1)).sum(-1)
    # The paper's reduction (the default): sums over the rollout's steps, value 0.5 * (R - V)^2.
    policy = -(logp * adv).sum()
    value = (0.5 * (torch.tensor([r0, r1]) - values[:2]) ** 2).sum()
    loss = policy + 0.5 * value - 0.01 * entropy.sum()
    params = dict(worker.named_parameters())
    expected = dict(zip(params, torch.autograd.grad(loss, list(params.values())), strict=True))

    gradients = worker.compute_gradients_from_episodes([_two_step_rollout()])

    logged = worker.metrics.peek(DEFAULT_MODULE_ID)
    assert logged["policy_loss"] == pytest.approx(policy.item(), rel=1e-5)
    assert logged["vf_loss"] == pytest.approx(value.item(), rel=1e-5)
    assert logged["entropy"] == pytest.approx(entropy.sum().item(), rel=1e-5)
    assert logged["advantage_mean"] == pytest.approx(adv.mean().item(), rel=1e-5)
    assert set(gradients) == set(expected)
    for name, grad in gradients.items():
        np.testing.assert_allclose(grad, expected[name].numpy(), rtol=1e-4, atol=1e-7)

    # Adam's first step moves each weight by lr * g / (|g| + eps) (bias-corrected moments).
    assert central.apply_named_gradients(gradients, env_steps_sampled_lifetime=2) == 1
    for name, param in central.named_parameters():
        g = expected[name]
        np.testing.assert_allclose(param.detach(), before[name] - 1e-4 * g / (g.abs() + 1e-8), rtol=1e-5, atol=1e-7)


def test_central_adam_steps_as_torchs_default_adam_bit_for_bit():
    # The central learner's Adam is torch's multi-tensor ("foreach") one, for speed: the same arithmetic.
    central = _learner()
    reference = {name: p.detach().clone().requires_grad_(True) for name, p in central.named_parameters()}
    adam = torch.optim.Adam(list(reference.values()), lr=1e-4)
    rng = np.random.default_rng(0)
    for update in range(5):
        gradients = {name: rng.normal(size=p.shape).astype(np.float32) for name, p in reference.items()}
        central.apply_named_gradients(gradients, env_steps_sampled_lifetime=20 * (update + 1))
        for name, p in reference.items():
            p.grad = torch.from_numpy(gradients[name])
        adam.step()
    for name, param in central.named_parameters():
        assert torch.equal(param.detach(), reference[name].detach()), name


@pytest.mark.parametrize("optimizer", ["adam", "adam_amsgrad"])
@pytest.mark.parametrize("bad_value", [None, float("nan"), float("inf")])
def test_central_step_is_rllibs_own_with_finite_and_non_finite_gradients(optimizer, bad_value):
    # A3C's step checks finiteness once for all gradients; the parameters must come out as
    # RLlib's `TorchLearner.apply_gradients` leaves them (nan/inf: set to finite values, then stepped).
    ours, rllibs = _learner(optimizer=optimizer), _learner(optimizer=optimizer)
    rllibs.module.set_state(ours.module.get_state())
    rng = np.random.default_rng(1)
    for update in range(3):
        gradients = {name: rng.normal(size=p.shape).astype(np.float32) for name, p in ours.named_parameters()}
        if bad_value is not None and update == 1:
            next(iter(gradients.values())).flat[0] = bad_value
        ours.apply_named_gradients(gradients, env_steps_sampled_lifetime=20 * (update + 1))
        by_param = {}
        for name, param in rllibs.named_parameters():
            param.grad = None
            by_param[param] = torch.from_numpy(gradients[name].copy())
        TorchLearner.apply_gradients(rllibs, by_param)
    for (name, param), (_, reference) in zip(ours.named_parameters(), rllibs.named_parameters(), strict=True):
        assert torch.isfinite(param).all(), name
        assert torch.equal(param.detach(), reference.detach()), name


LR_SCHEDULE = [[0, 1e-3], [100, 1e-4]]
"""Linear from 1e-3 at 0 env steps to 1e-4 at 100, then constant: five 20-step updates cover it."""


def _scheduled_lr(env_steps: int) -> float:
    return float(np.interp(env_steps, *zip(*LR_SCHEDULE, strict=True)))


def test_lr_schedule_advances_with_the_env_steps_of_the_applied_updates():
    # RLlib's order: the update that takes the count to t leaves lr(t) for the next update.
    central = _learner(lr=LR_SCHEDULE)
    optimizer = central.get_optimizer(DEFAULT_MODULE_ID)
    ones = {name: np.ones(p.shape, np.float32) for name, p in central.named_parameters()}
    applied, previous = [], 0
    for env_steps in range(20, 161, 20):
        assert optimizer.param_groups[0]["lr"] == pytest.approx(_scheduled_lr(previous), rel=1e-6)
        before = {name: p.detach().clone() for name, p in central.named_parameters()}
        central.apply_named_gradients(ones, env_steps_sampled_lifetime=env_steps)
        # With a constant gradient Adam's bias-corrected step is lr * g / (|g| + eps): every weight moves by lr.
        moves = torch.cat([(before[name] - p.detach()).flatten() for name, p in central.named_parameters()])
        applied.append(moves.mean().item())
        np.testing.assert_allclose(moves.numpy(), applied[-1], rtol=1e-2)
        assert optimizer.param_groups[0]["lr"] == pytest.approx(_scheduled_lr(env_steps), rel=1e-6)
        # The lr the learner reports (`learners/<module>/default_optimizer_learning_rate`) is the one it set.
        reported = central.metrics.peek((DEFAULT_MODULE_ID, "default_optimizer_learning_rate"))
        assert reported == pytest.approx(_scheduled_lr(env_steps), rel=1e-6)
        central.metrics.reduce()  # As the driver does: the next peek sees the next update only.
        previous = env_steps
    expected = [_scheduled_lr(t) for t in range(0, 141, 20)]  # 1e-3, 8.2e-4, ..., 1e-4, 1e-4, 1e-4
    np.testing.assert_allclose(applied, expected, rtol=1e-2)


def test_lr_schedule_runs_on_the_shared_rmsprop():
    central = _learner(lr=LR_SCHEDULE, optimizer="rmsprop_shared")
    ones = {name: np.ones(p.shape, np.float32) for name, p in central.named_parameters()}
    central.apply_named_gradients(ones, env_steps_sampled_lifetime=50)
    assert central.get_optimizer(DEFAULT_MODULE_ID).param_groups[0]["lr"] == pytest.approx(5.5e-4, rel=1e-6)


def test_a_workers_learner_neither_sets_nor_reports_an_lr():
    # It never steps its optimizer: the central learner's lr is the only one that is applied.
    worker = _learner(lr=LR_SCHEDULE)
    worker.compute_gradients_from_episodes([_two_step_rollout()])
    logged = worker.metrics.peek(DEFAULT_MODULE_ID)
    assert "policy_loss" in logged and "default_optimizer_learning_rate" not in logged


@pytest.mark.parametrize("schedule", [[[0, 0.01], [1000, 0.0]], "0.01", True])
def test_entropy_coeff_must_be_a_number(schedule):
    config = A3CConfig().environment("CartPole-v1").training(entropy_coeff=schedule)
    with pytest.raises(ValueError, match=r"A3C's entropy_coeff must be a number \(only lr takes"):
        config.validate()


def test_entropy_coeff_accepts_numpy_floats():
    A3CConfig().environment("CartPole-v1").training(entropy_coeff=np.float32(0.02)).validate()


def test_gradient_clipping_caps_the_global_norm():
    clipped = _learner(grad_clip=1e-3, grad_clip_by="global_norm")
    gradients = clipped.compute_gradients_from_episodes([_two_step_rollout()])
    norm = math.sqrt(sum(float((g**2).sum()) for g in gradients.values()))
    assert norm == pytest.approx(1e-3, rel=1e-4)


def test_rmsprop_shared_builds_rmsprop_with_the_papers_settings():
    learner = _learner(optimizer="rmsprop_shared")
    optimizer = learner.get_optimizer(DEFAULT_MODULE_ID)
    assert isinstance(optimizer, torch.optim.RMSprop)
    assert optimizer.param_groups[0]["alpha"] == 0.99 and optimizer.param_groups[0]["eps"] == 0.1
    assert optimizer.param_groups[0]["lr"] == pytest.approx(1e-4)


def test_unknown_optimizer_is_rejected():
    with pytest.raises(ValueError, match="optimizer"):
        A3CConfig().environment("CartPole-v1").training(optimizer="sgd").validate()
