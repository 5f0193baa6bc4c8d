"""A3C workers with K envs in lockstep: rollout layout, per-env returns and TP targets, the gradient by hand.

The worker is built in-process (no Ray actor) on `StepCounterEnv`, whose
observation is the step index since reset, so every chunk can be checked
against the true position of each step in its own environment's episode.
"""

import copy

import numpy as np
import pytest
import torch
from ray.rllib.core import DEFAULT_MODULE_ID
from ray.rllib.core.columns import Columns
from ray.rllib.utils.postprocessing.zero_padding import unpad_data_if_necessary

import rl_tp
from rl_tp._seams.rllib import learner_connector
from rl_tp.algorithms import A3CConfig
from rl_tp.algorithms.a3c.env_runner import A3CEnvRunner
from rl_tp.algorithms.a3c.returns import n_step_returns, value_targets
from tests.tp.helpers import StepCounterEnv

GAMMA = 0.9
T_MAX = 4
K = 3
EPISODE_LENGTH = 5
MEAN_LENGTH = 4.0  # The N the TP targets are checked against.


def _worker(
    num_envs: int = K,
    tp_coeff: float = 0.5,
    truncate: bool = False,
    on_episode_end=None,
    model_config=None,
    metrics_report_interval_s: float = 0.25,
    loss_reduction: str = "sum",
) -> A3CEnvRunner:
    config = (
        A3CConfig()
        .environment(StepCounterEnv, env_config={"length": EPISODE_LENGTH, "truncate": truncate})
        .env_runners(num_envs_per_env_runner=num_envs)
        .rl_module(model_config=model_config or {"fcnet_hiddens": [8]})
        .training(
            t_max=T_MAX,
            gamma=GAMMA,
            grad_clip=None,
            metrics_report_interval_s=metrics_report_interval_s,
            loss_reduction=loss_reduction,
        )
        .debugging(seed=0)
    )
    if on_episode_end is not None:
        config = config.callbacks(on_episode_end=on_episode_end)
    config = rl_tp.with_terminal_prediction(config, tp_coeff=tp_coeff)
    worker = A3CEnvRunner(config=config, worker_index=1, num_workers=1)
    worker.gradient_learner.fix_mean_episode_length(MEAN_LENGTH)
    return worker


def _step_indices(chunk) -> np.ndarray:
    """The step counter each observation of the chunk shows (lookback excluded)."""
    return np.array([obs[0] for obs in chunk.get_observations()])


def test_rollouts_cut_each_env_into_its_own_consecutive_chunks():
    worker = _worker()
    next_start = {}
    lengths_seen = []
    for _ in range(6):
        chunks, env_steps = worker.sample_rollout()
        # As RLlib's sampler: at least t_max * K env steps, fewer than one more lockstep beyond.
        assert T_MAX * K <= env_steps < T_MAX * K + K
        assert sum(len(c) for c in chunks) == env_steps
        for chunk in chunks:
            steps = _step_indices(chunk)
            # Each chunk is one env's consecutive steps, indexed within its own episode.
            np.testing.assert_array_equal(steps, np.arange(chunk.t_started, chunk.t_started + len(chunk) + 1))
            if chunk.id_ in next_start:
                assert chunk.t_started == next_start.pop(chunk.id_)
            else:
                assert chunk.t_started == 0
            if chunk.is_terminated:
                assert steps[-1] == EPISODE_LENGTH
                lengths_seen.append(chunk.t)
            else:
                next_start[chunk.id_] = chunk.t
    assert lengths_seen and set(lengths_seen) == {EPISODE_LENGTH}
    metrics = worker.get_metrics()
    assert metrics["episode_len_mean"] == EPISODE_LENGTH
    assert metrics["num_episodes_lifetime"] == len(lengths_seen)


def test_one_env_rollouts_are_exactly_t_max_steps():
    worker = _worker(num_envs=1)
    for _ in range(5):  # Across episode ends (length 5, t_max 4).
        chunks, env_steps = worker.sample_rollout()
        assert env_steps == T_MAX == sum(len(c) for c in chunks)


@pytest.mark.parametrize("num_envs", [1, K], ids=["K=1", f"K={K}"])
@pytest.mark.parametrize("reduction", ["sum", "mean"])
def test_gradient_matches_the_papers_formula_by_hand(num_envs, reduction):
    """The A3C-TP loss written out as the authors' code reduces it ("sum"), and the all-means option.

    sum:  (1/K) [ sum_t (-log pi * A - 0.01 * H) + 0.5 * sum_t 0.5 * A^2 ] + lambda * mean_t (p - y)^2
    mean: mean_t(-log pi * A) + 0.5 * mean_t A^2 - 0.01 * mean_t H + (lambda / t_max) * mean_t (p - y)^2
    with lambda = 0.5 (the paper's units) and the sums over every step of the worker's K envs.
    """
    lambda_tp = 0.5
    worker = _worker(num_envs=num_envs, tp_coeff=lambda_tp, loss_reduction=reduction)
    worker.sample_rollout()  # Move the envs off their reset so chunks continue and end mid-rollout.
    chunks, env_steps = worker.sample_rollout()
    assert any(c.is_terminated for c in chunks) and any(c.t_started > 0 for c in chunks)
    module = worker.module
    by_hand = copy.deepcopy(chunks)  # The learner connector elongates its chunks in place.

    policy_terms, value_terms, entropies, tp_terms = [], [], [], []
    for chunk in by_hand:
        obs = torch.tensor(np.stack(chunk.get_observations()))
        out = module.forward_train({Columns.OBS: obs})
        values = module.compute_values({Columns.OBS: obs}, embeddings=out[Columns.EMBEDDINGS])
        # Each env's returns bootstrap on its own last observation (zero after a terminal step).
        running = 0.0 if chunk.is_terminated else float(values[-1].detach())
        returns = []
        for reward in reversed(chunk.get_rewards()):
            running = float(reward) + GAMMA * running
            returns.insert(0, running)
        returns = torch.tensor(returns)
        logits = out[Columns.ACTION_DIST_INPUTS][:-1]
        logp_all = torch.log_softmax(logits, -1)
        actions = torch.tensor(np.asarray(chunk.get_actions()), dtype=torch.long)
        advantages = (returns - values[:-1]).detach()
        policy_terms.append(-(logp_all[torch.arange(len(chunk)), actions] * advantages))
        value_terms.append((returns - values[:-1]) ** 2)
        entropies.append(-(logp_all.exp() * logp_all).sum(-1))
        # TP target of each step: its index in its own env's episode over N.
        targets = torch.clamp(obs[:-1, 0] / MEAN_LENGTH, max=1.0)
        tp_terms.append((module.predict_terminal(out[Columns.EMBEDDINGS][:-1]) - targets) ** 2)
    policy_t, squared_t, entropy_t, tp_t = (torch.cat(t) for t in (policy_terms, value_terms, entropies, tp_terms))
    assert len(policy_t) == env_steps == T_MAX * num_envs
    tp = tp_t.mean()
    if reduction == "sum":
        policy, value, entropy = (t.sum() / num_envs for t in (policy_t, 0.5 * squared_t, entropy_t))
        loss = policy + 0.5 * value - 0.01 * entropy + lambda_tp * tp
    else:
        policy, value, entropy = policy_t.mean(), squared_t.mean(), entropy_t.mean()
        loss = policy + 0.5 * value - 0.01 * entropy + lambda_tp / T_MAX * tp
    params = dict(worker.gradient_learner.named_parameters())
    expected = dict(zip(params, torch.autograd.grad(loss, list(params.values()), allow_unused=True), strict=True))

    gradients = worker.gradient_learner.compute_gradients_from_episodes(chunks)

    worker.gradient_learner.log_tp_diagnostics()  # What a worker does when it reports its metrics.
    logged = worker.gradient_learner.metrics.peek(DEFAULT_MODULE_ID)
    assert logged["policy_loss"] == pytest.approx(policy.item(), rel=1e-5)
    assert logged["vf_loss"] == pytest.approx(value.item(), rel=1e-5)
    assert logged["entropy"] == pytest.approx(entropy.item(), rel=1e-5)
    assert logged["tp_loss"] == pytest.approx(tp.item(), rel=1e-5)
    assert set(gradients) == {name for name, g in expected.items() if g is not None}
    for name, grad in gradients.items():
        np.testing.assert_allclose(grad, expected[name].numpy(), rtol=1e-4, atol=1e-6)


def test_time_limit_truncation_bootstraps_on_the_final_observation():
    worker = _worker(num_envs=2, truncate=True)
    chunks = [c for _ in range(3) for c in worker.sample_rollout()[0]]
    truncated = [c for c in chunks if c.is_truncated]
    assert truncated and all(_step_indices(c)[-1] == EPISODE_LENGTH for c in truncated)
    assert not any(c.is_terminated for c in chunks)


def test_callbacks_see_whole_episodes():
    seen = []

    def on_episode_end(*, episode, prev_episode_chunks, **kwargs):
        seen.append((sum(len(c) for c in prev_episode_chunks) + len(episode), episode.t, episode.is_terminated))

    worker = _worker(on_episode_end=on_episode_end)
    for _ in range(5):
        chunks, _ = worker.sample_rollout()
        worker.gradient_learner.compute_gradients_from_episodes(chunks)  # Mutates its own chunks only.
    assert seen and all(entry == (EPISODE_LENGTH, EPISODE_LENGTH, True) for entry in seen)


def test_recurrent_returns_bootstrap_on_each_chunks_own_slot():
    worker = _worker(model_config={"fcnet_hiddens": [8], "use_lstm": True, "lstm_cell_size": 8, "max_seq_len": T_MAX})
    worker.sample_rollout()
    chunks, _ = worker.sample_rollout()
    lengths = [len(c) + 1 for c in chunks]  # Each elongated by its bootstrap slot.
    rewards = [np.asarray(c.get_rewards(), np.float32) for c in chunks]
    terminated = [c.is_terminated for c in chunks]
    learner = worker.gradient_learner
    batch = learner_connector(learner)(
        rl_module=learner.module, batch={}, episodes=chunks, shared_data={}, metrics=learner.metrics
    )
    module_batch = batch[DEFAULT_MODULE_ID]
    values = worker.module.compute_values(module_batch)  # [rows, max_seq_len], zero-padded per chunk
    targets = value_targets(module_batch, values).detach().numpy()
    flat_values = unpad_data_if_necessary(lengths, values.detach().numpy())
    flat_targets = unpad_data_if_necessary(lengths, targets)
    start = 0
    for length, chunk_rewards, is_terminated in zip(lengths, rewards, terminated, strict=True):
        slot_value = 0.0 if is_terminated else float(flat_values[start + length - 1])
        np.testing.assert_allclose(
            flat_targets[start : start + length - 1],
            n_step_returns(chunk_rewards, slot_value, GAMMA),
            rtol=1e-5,
            atol=1e-6,
        )
        start += length


def test_a_recurrent_rollout_is_one_sequence_with_its_bootstrap_step():
    """A3C's default max_seq_len is t_max + 1: a full chunk and its bootstrap slot make one sequence, unpadded."""
    worker = _worker(num_envs=1, model_config={"fcnet_hiddens": [8], "use_lstm": True, "lstm_cell_size": 8})
    assert worker.module.model_config["max_seq_len"] == T_MAX + 1
    worker.sample_rollout()
    chunks, _ = worker.sample_rollout()
    learner = worker.gradient_learner
    batch = learner_connector(learner)(
        rl_module=learner.module, batch={}, episodes=chunks, shared_data={}, metrics=learner.metrics
    )
    observations = batch[DEFAULT_MODULE_ID][Columns.OBS]
    # One [T_MAX + 1]-step row per chunk (an episode that ends inside the rollout gives two chunks).
    assert observations.shape[:2] == (len(chunks), T_MAX + 1)


def test_env_to_module_connectors_are_refused():
    config = A3CConfig().environment("CartPole-v1").env_runners(env_to_module_connector=lambda env, spaces, device: [])
    with pytest.raises(ValueError, match="runs no env-to-module or module-to-env connector"):
        config.validate()


def test_worker_reports_its_metrics_at_most_once_per_interval_and_loses_none():
    worker = _worker(metrics_report_interval_s=3600.0)
    first, *later = [worker.sample_and_compute_gradients() for _ in range(4)]
    assert first["env_runner_metrics"] is not None and first["learner_metrics"] is not None
    assert all(r["env_runner_metrics"] is None and r["learner_metrics"] is None for r in later)
    # The three unreported rollouts are held on the worker, not dropped: the next report has them all.
    held = worker.get_metrics()
    assert held["num_env_steps_sampled"].peek() == sum(r["env_steps"] for r in later) == 3 * T_MAX * K
    # The learner's report carries the latest update's loss terms and TP diagnostics.
    learned = worker.gradient_learner.report_metrics()[DEFAULT_MODULE_ID]
    assert {"policy_loss", "vf_loss", "entropy", "tp_loss", "tp_valid_fraction"} <= set(learned)


def test_worker_with_interval_zero_reports_with_every_update():
    worker = _worker(metrics_report_interval_s=0.0)
    results = [worker.sample_and_compute_gradients() for _ in range(3)]
    assert all(r["env_runner_metrics"] is not None and r["learner_metrics"] is not None for r in results)
    for result in results:
        assert result["env_runner_metrics"]["num_env_steps_sampled"].peek() == result["env_steps"]
        assert "tp_loss" in result["learner_metrics"][DEFAULT_MODULE_ID]
