"""The Hogwild A3C-TP yardstick of `benchmarks/references.py`: real workers that learn into shared memory.

Two networks as rl-tp builds them, each with a TP head: throughput's CartPole network (feed-forward,
discrete actions) and a small LSTM on Pendulum (recurrent, continuous actions clipped for the env,
episodes truncated; on PyTorch's own kernels). Each run must take env steps and updates, move every
shared weight (and keep it finite) and advance the shared Adam by one step per update: the parent
sees what the forked workers wrote only if the weights and the statistics are really shared. The
loss is held to the authors' formula on a hand-written rollout.
"""

import copy
import sys
from pathlib import Path

import gymnasium as gym
import pytest
import torch
from ray.rllib.core import DEFAULT_MODULE_ID

import rl_tp
from rl_tp.algorithms import A3CConfig

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # as the scripts import each other
import references  # noqa: E402
import throughput  # noqa: E402

RUN_S = 1.5


def _cartpole_module() -> torch.nn.Module:
    return throughput.network_and_env("cartpole")[0]


def _pendulum_lstm_module() -> torch.nn.Module:
    env = gym.make("Pendulum-v1")
    config = (
        A3CConfig()
        .environment("Pendulum-v1")
        .rl_module(model_config={"fcnet_hiddens": [16], "use_lstm": True, "lstm_cell_size": 16})
    )
    config = rl_tp.with_terminal_prediction(config, tp_coeff=0.5, head="linear", clip=False)
    return config.get_rl_module_spec(spaces={DEFAULT_MODULE_ID: (env.observation_space, env.action_space)}).build()


CASES = {  # (network, env, CPU kernels)
    "cartpole_mlp": (_cartpole_module, "CartPole-v1", "onednn"),
    "pendulum_lstm": (_pendulum_lstm_module, "Pendulum-v1", "pytorch_kernels"),
}


@pytest.mark.parametrize("case", CASES)
def test_two_workers_step_the_shared_weights_and_the_shared_adam(case):
    build, env_id, kernels = CASES[case]
    built = []  # (the shared module, its initial weights)

    def make_module() -> torch.nn.Module:
        module = build()
        built.append((module, copy.deepcopy(dict(module.named_parameters()))))
        return module

    figures = references.hogwild_a3c_tp(
        make_module, lambda: gym.make(env_id), num_workers=2, seconds=RUN_S, kernels=kernels
    )

    assert figures["env_steps_per_s"] > 0 and figures["updates_per_s"] > 0
    # A rollout is 1 to t_max env steps (10% leeway: the two counters are read a moment apart).
    steps_per_update = figures["env_steps_per_s"] / figures["updates_per_s"]
    assert 0.9 <= steps_per_update <= 1.1 * references.T_MAX
    ((module, initial),) = built
    for name, param in module.named_parameters():
        assert torch.isfinite(param).all(), name
        assert not torch.equal(param, initial[name]), f"{name} never moved"
    # One Adam step per update, every parameter's; the lock-free workers may lose a rare increment.
    updates = figures["updates"]
    assert updates >= 2 * references.WARMUP_ROLLOUTS
    assert 0.95 * updates <= figures["shared_adam_step"] <= updates


def test_a_worker_that_dies_fails_the_run_with_its_exit_code():
    def broken_env() -> gym.Env:
        raise OSError("no env here")

    with pytest.raises(RuntimeError, match="worker 0 died with exit code 1|worker 1 died with exit code 1"):
        references.hogwild_a3c_tp(_cartpole_module, broken_env, num_workers=2, seconds=RUN_S)


def _rollout(predictions: torch.Tensor) -> references._Rollout:
    return references._Rollout(
        logps=list(torch.tensor([-1.0, -2.0])),
        entropies=list(torch.tensor([0.1, 0.2])),
        values=list(torch.tensor([0.5, 1.0])),
        predictions=list(predictions),
        rewards=[1.0, 2.0],
        step_indices=[4, 5],
        bootstrap=3.0,
    )


def test_the_loss_is_the_authors_sums_for_a3c_and_the_tp_mean():
    # n-step returns 5.9203 and 4.97, advantages 5.4203 and 3.97; TP targets 4/10 and 5/10.
    a3c = (5.4203 + 2 * 3.97) - 0.01 * 0.3 + 0.5 * 0.5 * (5.4203**2 + 3.97**2)
    tp = (0.1**2 + 0.1**2) / 2
    loss = references._a3c_tp_loss(_rollout(torch.tensor([0.3, 0.6])), mean_length=10.0, tp_coeff=0.5)
    assert loss.item() == pytest.approx(a3c + 0.5 * tp, rel=1e-5)
    # Before N is known the TP term is zero, and the head still gets a (zero) gradient.
    predictions = torch.tensor([0.3, 0.6], requires_grad=True)
    loss = references._a3c_tp_loss(_rollout(predictions), mean_length=None, tp_coeff=0.5)
    assert loss.item() == pytest.approx(a3c, rel=1e-5)
    loss.backward()
    assert torch.equal(predictions.grad, torch.zeros(2))
