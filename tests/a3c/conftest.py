"""Small A3C configs for the tests (the 2-CPU `ray_session` fixture lives in tests/conftest.py)."""

import pytest

from rl_tp.algorithms import A3CConfig


def _cartpole_config(seconds_per_iteration: float = 2.0, hidden: int = 32) -> A3CConfig:
    """A3C on CartPole with 2 workers and a small network, `seconds_per_iteration` per `train()`."""
    return (
        A3CConfig()
        .environment("CartPole-v1")
        .env_runners(num_env_runners=2)
        .rl_module(model_config={"fcnet_hiddens": [hidden, hidden]})
        .reporting(min_time_s_per_iteration=seconds_per_iteration)
        .debugging(seed=0)
    )


@pytest.fixture(scope="session")
def cartpole_config():
    """Factory: `cartpole_config(seconds_per_iteration=2.0, hidden=32) -> A3CConfig`."""
    return _cartpole_config
