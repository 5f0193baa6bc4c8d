"""The TP learner connector on real RLlib episodes that span rollout fragments.

`StepCounterEnv` puts the true step index in the observation, so every valid
target times N must equal that index, whichever fragment the step came from.
"""

import copy

import numpy as np
import pytest
from ray.rllib.algorithms.impala import IMPALAConfig
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core.columns import Columns
from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

from rl_tp import with_terminal_prediction
from rl_tp._seams.rllib import learner_connector
from rl_tp.tp.columns import TP_MASK, TP_TARGETS
from tests.tp.helpers import StepCounterEnv

EPISODE_LENGTH = 11
FRAGMENT = 7  # Shorter than an episode, so chunks start mid-episode.
N = 11.0


def _config(config_class, lstm):
    config = (
        config_class()
        .environment(StepCounterEnv, env_config={"length": EPISODE_LENGTH})
        .env_runners(num_env_runners=0, rollout_fragment_length=FRAGMENT)
        .training(train_batch_size=FRAGMENT * 4)
    )
    if lstm:
        config = config.rl_module(model_config={"use_lstm": True, "max_seq_len": 5, "lstm_cell_size": 8})
    return with_terminal_prediction(config, tp_coeff=0.5, clip=False)


def _sample_chunks(config, num_samples=5):
    env_runner = SingleAgentEnvRunner(config=config)
    chunks = []
    for _ in range(num_samples):
        chunks.extend(env_runner.sample(num_timesteps=FRAGMENT, random_actions=True))
    env_runner.stop()
    return chunks


@pytest.mark.parametrize("config_class", [PPOConfig, IMPALAConfig], ids=["ppo", "impala"])
@pytest.mark.parametrize("lstm", [False, True], ids=["mlp", "lstm"])
def test_targets_equal_true_step_index_over_n(config_class, lstm):
    config = _config(config_class, lstm)
    chunks = _sample_chunks(config)
    assert any(chunk.t_started > 0 for chunk in chunks), "the test needs chunks that start mid-episode"

    learner = config.build_learner(env=StepCounterEnv({"length": EPISODE_LENGTH}))
    learner.fix_mean_episode_length(N)
    batch = learner_connector(learner)(
        rl_module=learner.module, batch={}, episodes=copy.deepcopy(chunks), shared_data={}, metrics=learner.metrics
    )["default_policy"]

    valid = np.asarray(batch[Columns.LOSS_MASK], dtype=bool)
    true_index = np.asarray(batch[Columns.OBS])[..., 0]
    targets = np.asarray(batch[TP_TARGETS])
    assert targets.shape == true_index.shape
    np.testing.assert_allclose(targets[valid] * N, true_index[valid], atol=1e-4)
    assert np.asarray(batch[TP_MASK])[valid].all()
    # Every step of every chunk got a target, including those of chunks that started late.
    assert valid.sum() == sum(len(chunk) for chunk in chunks)
    assert true_index[valid].max() == EPISODE_LENGTH - 1


def test_no_n_yet_masks_all_targets():
    config = _config(PPOConfig, lstm=False)
    chunks = _sample_chunks(config, num_samples=2)
    learner = config.build_learner(env=StepCounterEnv({"length": EPISODE_LENGTH}))
    batch = learner_connector(learner)(
        rl_module=learner.module, batch={}, episodes=chunks, shared_data={}, metrics=learner.metrics
    )["default_policy"]
    assert not np.asarray(batch[TP_MASK]).any()
