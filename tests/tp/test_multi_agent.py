"""Terminal Prediction on a multi-agent config: Mini Pommerman's two agents, with two policies or one shared.

Each policy gets its own TP head, loss and metrics, whichever of `with_terminal_prediction` and
`apply_network_preset` comes first; N is one tracker's for the whole run (the env steps of each
finished game); and with `tp_coeff = 0` every policy's loss is the base algorithm's bit for bit.
"""

import copy

import pytest
import torch
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.env.multi_agent_env_runner import MultiAgentEnvRunner

import rl_tp
from rl_tp._seams.rllib import learner_connector
from rl_tp.envs.pommerman import MiniPommermanMultiAgentEnv
from rl_tp.models import apply_network_preset
from tests.waiting import metric, train_until

ENV_CONFIG = {"board_size": 6, "num_rigid": 4, "num_wood": 4, "num_items": 2}
TP_KEYS = {"tp_loss", "tp_prediction_mean", "tp_target_mean", "tp_episode_len_mean", "tp_valid_fraction"}
POLICIES = {"two": ("p0", "p1"), "shared": ("shared",)}


def _two_policies(agent_id, *args, **kwargs):
    return "p0" if agent_id == "agent_0" else "p1"


def _one_shared_policy(agent_id, *args, **kwargs):
    return "shared"


def _config(policies: str) -> PPOConfig:
    return (
        PPOConfig()
        .environment(MiniPommermanMultiAgentEnv, env_config=ENV_CONFIG)
        .multi_agent(
            policies=set(POLICIES[policies]),
            policy_mapping_fn=_two_policies if policies == "two" else _one_shared_policy,
        )
        .env_runners(num_env_runners=0, rollout_fragment_length=64)
        .training(train_batch_size_per_learner=256, minibatch_size=128, num_epochs=1)
        .debugging(seed=0)
    )


def _head_and_catalog(module) -> tuple[str, bool]:
    return type(module.catalog).__name__, hasattr(module, "tp_head")


@pytest.mark.usefixtures("ray_session")
@pytest.mark.parametrize(
    ("policies", "tp_first"),
    [("two", True), ("two", False), ("shared", False)],
    ids=["two-tp-first", "two-preset-first", "shared"],
)
def test_each_policy_gets_its_tp_head_loss_and_metrics(policies, tp_first):
    config = _config(policies)
    if tp_first:
        config = apply_network_preset(rl_tp.with_terminal_prediction(config, tp_coeff=0.5), "paper_pommerman")
    else:
        config = rl_tp.with_terminal_prediction(apply_network_preset(config, "paper_pommerman"), tp_coeff=0.5)
    ids = POLICIES[policies]
    algo = config.build_algo()
    try:
        results = train_until(
            algo, lambda rs: all(metric(rs[-1], f"learners/{p}/tp_episode_len_mean") is not None for p in ids)
        )
        calls = algo.learner_group.foreach_learner(
            lambda learner: {p: _head_and_catalog(learner.module[p]) for p in ids}
        )
        (modules,) = [call.get() for call in calls]
    finally:
        algo.stop()
    assert modules == {p: ("PaperPommermanCatalog", True) for p in ids}
    learners = results[-1]["learners"]
    for policy in ids:
        assert TP_KEYS <= set(learners[policy]), (policy, sorted(learners[policy]))
        assert 0.0 < learners[policy]["tp_loss"] < 1.0 and 0.0 < learners[policy]["tp_valid_fraction"] <= 1.0
    # One N for the run: every policy's targets divide by the same running mean game length.
    assert len({learners[p]["tp_episode_len_mean"] for p in ids}) == 1
    assert learners[ids[0]]["tp_episode_len_mean"] > 1.0


def test_zero_coeff_is_every_policys_base_loss_bit_for_bit():
    base = apply_network_preset(_config("two").env_runners(rollout_fragment_length=32), "paper_pommerman")
    runner = MultiAgentEnvRunner(config=base)
    episodes = runner.sample(num_timesteps=96)
    runner.stop()
    env = MiniPommermanMultiAgentEnv(ENV_CONFIG)
    learners = []
    for config in (base, rl_tp.with_terminal_prediction(base, tp_coeff=0.0)):
        torch.manual_seed(0)
        learners.append(config.build_learner(env=env))
    base_learner, tp_learner = learners
    tp_learner.fix_mean_episode_length(20.0)
    losses = []
    for learner in learners:
        batch = learner_connector(learner)(
            rl_module=learner.module,
            batch={},
            episodes=copy.deepcopy(episodes),
            shared_data={},
            metrics=learner.metrics,
        )
        per_policy = {}
        for policy in POLICIES["two"]:
            module = learner.module[policy]
            fwd_out = module.forward_train(batch[policy])
            config = learner.config.get_config_for_module(policy)
            per_policy[policy] = learner.compute_loss_for_module(
                module_id=policy, config=config, batch=batch[policy], fwd_out=fwd_out
            )
        losses.append(per_policy)
    for policy in POLICIES["two"]:
        tp_state = tp_learner.module[policy].state_dict()
        for name, value in base_learner.module[policy].state_dict().items():
            assert torch.equal(value, tp_state[name]), (policy, name)
        assert any(name.startswith("tp_head") for name in tp_state)
        assert torch.equal(losses[0][policy], losses[1][policy]) and losses[0][policy].item() != 0.0
