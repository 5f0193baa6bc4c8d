"""A3C with an LSTM network, with a Gaussian policy on a Box-action environment, and the authors' BipedalWalker."""

import numpy as np
import pytest
import tree
from ray.rllib.core.columns import Columns
from ray.rllib.core.distribution.torch.torch_distribution import TorchDiagGaussian

import rl_tp
from rl_tp.algorithms import A3CConfig
from rl_tp.models import apply_network_preset
from rl_tp.models.box_policy import SoftplusVarianceGaussian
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
        .env_runners(num_env_runners=1, num_envs_per_env_runner=num_envs)  # The state is read on worker 1.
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
        .env_runners(num_env_runners=1)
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


def _central_optimizer_settings(algo) -> dict:
    def read(learner):
        (optimizer,) = learner._named_optimizers.values()
        module = learner.module["default_policy"]
        return {
            "amsgrad": optimizer.param_groups[0]["amsgrad"],
            "dist": module.get_train_action_dist_cls().__name__,
            "tp_head": module.tp_head_activation,
        }

    return algo.learner_group.foreach_learner(read).result_or_errors[0].get()


def test_a3c_tp_on_bipedal_walker_with_every_authors_option(ray_session):
    """The authors' continuous A3C-TP: their env transforms, network, Gaussian, AMSGrad, linear unclipped TP."""
    config = (
        A3CConfig()
        .environment(
            "rl_tp/PaperBipedalWalker-v0",
            # A 100-step limit (gymnasium's own `max_episode_steps`) ends the first episodes soon: TP needs N.
            env_config={
                "observation_clip": 3.15,
                "observation_range": 10.0,
                "reward_clip": 1.0,
                "max_episode_steps": 100,
            },
        )
        .env_runners(num_env_runners=1, num_envs_per_env_runner=4)
        .training(optimizer="adam_amsgrad")
        .rl_module(model_config={"box_policy": "softplus_variance"})
        .reporting(min_time_s_per_iteration=1.0)
        .debugging(seed=0)
    )
    config = rl_tp.with_terminal_prediction(
        apply_network_preset(config, "paper_bipedal"), tp_coeff=0.5, head="linear", clip=False
    )
    algo = config.build_algo()
    try:
        # Until the TP tracker knows N (a first episode ended) and an update carried a TP loss.
        results = train_until(algo, lambda rs: metric(rs[-1], "learners/default_policy/tp_episode_len_mean", 0) > 0)
        result = results[-1]
        assert _central_optimizer_settings(algo) == {
            "amsgrad": True,
            "dist": SoftplusVarianceGaussian.__name__,
            "tp_head": "linear",
        }
        assert metric(result, "a3c/num_updates_lifetime", 0) > 0
        assert _finite_losses(result)
        assert np.isfinite(result["learners"]["default_policy"]["tp_loss"])
        assert result["learners"]["default_policy"]["tp_episode_len_mean"] <= 100
    finally:
        algo.stop()


def test_a_network_of_1d_convolutions_samples_without_onednn_and_learns_with_it():
    """`paper_bipedal` acts on PyTorch's own kernels (faster there at K envs) and learns on oneDNN's."""
    import torch

    from rl_tp.algorithms.a3c.env_runner import A3CEnvRunner, convolutions_are_1d

    config = apply_network_preset(
        A3CConfig()
        .environment("rl_tp/PaperBipedalWalker-v0")
        .env_runners(num_envs_per_env_runner=2)
        .training(t_max=4)
        .rl_module(model_config={"box_policy": "softplus_variance"}),
        "paper_bipedal",
    )
    worker = A3CEnvRunner(config=config, worker_index=1, num_workers=1)
    first_conv = next(m for m in worker.module.modules() if isinstance(m, torch.nn.Conv1d))
    seen = []
    first_conv.register_forward_pre_hook(lambda module, args: seen.append(torch.backends.mkldnn.enabled))
    enabled = torch.backends.mkldnn.enabled
    worker.sample_and_compute_gradients()
    assert len(seen) >= 5 and not any(seen[:-1]) and seen[-1]  # >= 4 locksteps without it, then one training pass
    assert torch.backends.mkldnn.enabled == enabled
    assert convolutions_are_1d(worker.module)
    assert not convolutions_are_1d(torch.nn.Sequential(torch.nn.Conv1d(1, 2, 3), torch.nn.Conv2d(2, 2, 3)))
    assert not convolutions_are_1d(torch.nn.Sequential(torch.nn.Linear(2, 2)))  # no convolution: nothing to gain


def test_a3c_refuses_an_unknown_box_policy_or_optimizer():
    with pytest.raises(ValueError, match="box_policy must be one of"):
        A3CConfig().environment("Pendulum-v1").rl_module(model_config={"box_policy": "beta"}).validate()
    with pytest.raises(ValueError, match=r"optimizer must be one of \('adam', 'adam_amsgrad', 'rmsprop_shared'\)"):
        A3CConfig().environment("Pendulum-v1").training(optimizer="amsgrad").validate()
