"""A3C's recurrent train batch, step by step: TP targets, recurrent states and the gradient by hand.

The worker is built in-process on `StepCounterEnv` (observation `[t, 0, 0, 0]`), so every row of
the zero-padded `[sequences, max_seq_len]` batch can be checked against the step it belongs to:
its TP target against t / N, its policy and value outputs against the module stepped through the
whole episode from reset by hand, and the gradient against the authors' formula with truncated
backpropagation every `max_seq_len` steps. Cases: K = 1 and K = 3 envs, episodes that end inside
a rollout, continuation chunks, and `max_seq_len` shorter than, equal to and longer than a chunk.
"""

import numpy as np
import pytest
import torch
from ray.rllib.core import DEFAULT_MODULE_ID
from ray.rllib.core.columns import Columns

import rl_tp
from rl_tp._seams.rllib import learner_connector
from rl_tp.algorithms import A3CConfig
from rl_tp.algorithms.a3c.env_runner import A3CEnvRunner
from rl_tp.tp.columns import TP_MASK, TP_PREDICTIONS, TP_TARGETS
from tests.tp.helpers import StepCounterEnv

GAMMA = 0.9
T_MAX = 4
EPISODE_LENGTH = 5
MEAN_LENGTH = 4.0
CASES = [(1, None), (3, None), (1, 3), (3, 3), (3, 10)]  # (K, max_seq_len); None: A3C's default t_max + 1
CASE_IDS = [f"K={k}-max_seq_len={m or 'default'}" for k, m in CASES]


def _recurrent_worker(num_envs: int, max_seq_len: int | None) -> A3CEnvRunner:
    model_config = {"fcnet_hiddens": [8], "use_lstm": True, "lstm_cell_size": 8}
    if max_seq_len is not None:
        model_config["max_seq_len"] = max_seq_len
    config = (
        A3CConfig()
        .environment(StepCounterEnv, env_config={"length": EPISODE_LENGTH})
        .env_runners(num_envs_per_env_runner=num_envs)
        .rl_module(model_config=model_config)
        .training(t_max=T_MAX, gamma=GAMMA)
        .debugging(seed=0)
    )
    worker = A3CEnvRunner(
        config=rl_tp.with_terminal_prediction(config, tp_coeff=0.5, clip=False), worker_index=1, num_workers=1
    )
    worker.gradient_learner.fix_mean_episode_length(MEAN_LENGTH)
    with torch.no_grad():  # A strong recurrence, so a wrong or missing state changes every output.
        for name, param in worker.module.named_parameters():
            if "weight_hh" in name:
                param.mul_(4.0)
    return worker


def _rollouts(worker: A3CEnvRunner, count: int = 5):
    """`count` rollouts' chunks (lookbacks included), each with its train batch, at fixed weights."""
    learner = worker.gradient_learner
    for _ in range(count):
        chunks, _ = worker.sample_rollout()
        facts = [(c.t_started, len(c), c.is_terminated) for c in chunks]  # before the connector elongates them
        batch = learner_connector(learner)(
            rl_module=learner.module, batch={}, episodes=chunks, shared_data={}, metrics=learner.metrics
        )
        yield facts, batch[DEFAULT_MODULE_ID]


def _pieces(module, t_started: int, length: int, max_seq_len: int) -> list[tuple[dict, dict]]:
    """The module stepped over the episode from reset to the chunk's bootstrap step, state cut every max_seq_len.

    The steps before the chunk only give its start state (no gradient); the chunk and its bootstrap
    step run in pieces of `max_seq_len`, each starting from the previous piece's detached state:
    truncated backpropagation as the learner's sequences cut it. Returns each piece's batch and output.
    """
    obs = torch.tensor([[t, 0.0, 0.0, 0.0] for t in range(t_started + length + 1)], dtype=torch.float32)[None]
    state = {k: v[None] for k, v in module.get_initial_state().items()}
    if t_started:
        with torch.no_grad():
            state = module.forward_train({Columns.OBS: obs[:, :t_started], Columns.STATE_IN: state})[Columns.STATE_OUT]
    pieces = []
    for start in range(t_started, t_started + length + 1, max_seq_len):
        piece = {Columns.OBS: obs[:, start : start + max_seq_len], Columns.STATE_IN: state}
        out = module.forward_train(piece)
        out[Columns.VF_PREDS] = module.compute_values(piece, embeddings=out[Columns.EMBEDDINGS])
        pieces.append((piece, out))
        state = {k: v.detach() for k, v in out[Columns.STATE_OUT].items()}
    return pieces


def _by_hand(module, t_started: int, length: int, max_seq_len: int) -> dict[str, torch.Tensor]:
    """Policy inputs, values and TP predictions of the chunk's `length` + 1 steps (`_pieces` joined)."""
    outs = [out for _, out in _pieces(module, t_started, length, max_seq_len)]
    keys = (Columns.ACTION_DIST_INPUTS, Columns.VF_PREDS, TP_PREDICTIONS)
    return {key: torch.cat([o[key] for o in outs], dim=1)[0] for key in keys}


def _unpad(data: np.ndarray, lengths: list[int], max_seq_len: int) -> np.ndarray:
    """The chunks' steps, one after another, out of a `[sequences, max_seq_len, ...]` zero-padded batch."""
    rows, offset = [], 0
    for length in lengths:
        rows.append(offset + np.arange(length))
        offset += -(-length // max_seq_len) * max_seq_len
    return data.reshape(-1, *data.shape[2:])[np.concatenate(rows)]


@pytest.mark.parametrize(("num_envs", "max_seq_len"), CASES, ids=CASE_IDS)
def test_every_valid_step_gets_the_tp_target_of_its_own_observation(num_envs, max_seq_len):
    worker = _recurrent_worker(num_envs, max_seq_len)
    seen_continuation = seen_end = False
    for facts, batch in _rollouts(worker):
        valid = (batch[TP_MASK] * batch[Columns.LOSS_MASK]).numpy() > 0
        np.testing.assert_array_equal(batch[TP_TARGETS].numpy()[valid], batch[Columns.OBS][..., 0].numpy()[valid] / 4)
        assert valid.sum() == sum(length for _, length, _ in facts)
        seen_continuation |= any(t > 0 for t, _, _ in facts)
        seen_end |= any(done for _, _, done in facts)
    assert seen_continuation and seen_end


@pytest.mark.parametrize(("num_envs", "max_seq_len"), CASES, ids=CASE_IDS)
def test_every_valid_step_sees_the_recurrent_state_of_its_own_episode(num_envs, max_seq_len):
    """Policy, value and TP outputs of the train batch equal the module stepped from the episode's reset."""
    worker = _recurrent_worker(num_envs, max_seq_len)
    module = worker.module
    sequence = module.model_config["max_seq_len"]
    for facts, batch in _rollouts(worker):
        with torch.no_grad():
            out = module.forward_train(batch)
            out[Columns.VF_PREDS] = module.compute_values(batch, embeddings=out[Columns.EMBEDDINGS])
        lengths = [length + 1 for _, length, _ in facts]  # each chunk elongated by its bootstrap step
        keys = (Columns.ACTION_DIST_INPUTS, Columns.VF_PREDS, TP_PREDICTIONS)
        flat = {key: _unpad(out[key].numpy(), lengths, sequence) for key in keys}
        start = 0
        for t_started, length, _ in facts:
            with torch.no_grad():
                expected = _by_hand(module, t_started, length, sequence)
            for key, values in flat.items():
                np.testing.assert_allclose(values[start : start + length], expected[key][:length].numpy(), atol=1e-5)
            start += length + 1


@pytest.mark.parametrize(
    ("num_envs", "max_seq_len"), [(1, None), (3, None), (3, 3)], ids=["K=1", "K=3", "K=3-max_seq_len=3"]
)
def test_recurrent_gradient_matches_the_papers_formula_by_hand(num_envs, max_seq_len):
    """(1/K) [ sum_t (-log pi * A - 0.01 * H) + 0.5 * sum_t 0.5 * A^2 ] + lambda * mean_t (p - y)^2 on an LSTM."""
    worker = _recurrent_worker(num_envs, max_seq_len)
    module, learner = worker.module, worker.gradient_learner
    sequence = module.model_config["max_seq_len"]
    worker.sample_rollout()
    chunks, _ = worker.sample_rollout()
    assert any(c.is_terminated for c in chunks) and any(c.t_started > 0 for c in chunks)
    policy, value, entropy, tp = [], [], [], []
    for chunk in chunks:
        t0, length = chunk.t_started, len(chunk)
        out = _by_hand(module, t0, length, sequence)
        values = out[Columns.VF_PREDS]
        steps = torch.arange(t0, t0 + length, dtype=torch.float32)
        running = 0.0 if chunk.is_terminated else float(values[-1].detach())
        returns = []
        for reward in reversed(chunk.get_rewards()):
            running = float(reward) + GAMMA * running
            returns.insert(0, running)
        advantages = torch.tensor(returns) - values[:-1]
        logp_all = torch.log_softmax(out[Columns.ACTION_DIST_INPUTS][:-1], -1)
        actions = torch.tensor(np.asarray(chunk.get_actions()), dtype=torch.long)
        policy.append(-(logp_all[torch.arange(length), actions] * advantages.detach()))
        value.append(0.5 * advantages**2)
        entropy.append(-(logp_all.exp() * logp_all).sum(-1))
        tp.append((out[TP_PREDICTIONS][:-1] - steps / MEAN_LENGTH) ** 2)
    p, v, h = (torch.cat(t).sum() / num_envs for t in (policy, value, entropy))
    loss = p + 0.5 * v - 0.01 * h + 0.5 * torch.cat(tp).mean()
    params = dict(learner.named_parameters())
    expected = dict(zip(params, torch.autograd.grad(loss, list(params.values()), allow_unused=True), strict=True))

    gradients = learner.compute_gradients_from_episodes(chunks)

    assert set(gradients) == {name for name, g in expected.items() if g is not None}
    for name, grad in gradients.items():
        np.testing.assert_allclose(grad, expected[name].numpy(), rtol=1e-4, atol=1e-6, err_msg=name)
