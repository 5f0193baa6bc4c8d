"""The clock check: does A3C-TP's head learn i/N where the observation carries it (`rl_tp/Clock-v0`)?

On `ClockEnv` every episode lasts exactly 100 steps and the first observation feature is
t/100, so once N = 100 the TP target i/N is written on the input. Each row trains one A3C-TP
worker in this process (`A3CEnvRunner`, its own learner applying its own gradients: A3C with
one worker, no Ray, no driver; N fixed at the clock's length, which is what the tracker would
report) for a fixed number of updates, then plays fresh episodes step by step with the
module, its recurrent state carried, and scores the TP head against i/N (correlation and
R^2). Beside it, what the trunk's features hold: the mean |feature| (a tanh/LSTM output near
1 is saturated), and a least-squares linear probe of i/N on the same features (its R^2 and
the norm of its weights, against the head's own weight norm): a probe that fits with weights
thousands of times the head's says the information is there only in tiny variations of
saturated features, out of reach of a head that Adam moves by about lr per update.

In-process rows (4,000 updates each): a feed-forward trunk (RLlib's MLP) and an LSTM trunk,
each at the paper's lambda_TP 0.5 with RLlib's default heads (one linear layer each for policy
and value); the LSTM with the value loss switched off (`vf_loss_coeff` 0), which isolates what
the value loss does to the shared trunk; the LSTM with two 256-unit hidden layers in the policy
and value heads (`head_fcnet_hiddens`), whose value head can reach the returns' scale without
driving the trunk into saturation; and `paper_bipedal` (the authors' Conv1d + LSTM(128) network
and init, their Gaussian, Adam with amsgrad: the BipedalWalker study's setting) on a 24-feature,
four-torque clock.

Distributed rows (`ray_*`, `--seconds` of training each): the real algorithm on a 2-CPU Ray
session, N from the run's tracker actor, the learner's module restored from `algo.save()` and
scored as above: A3C with K = 1 and 8 envs and 1 and 2 requests in flight, on the central and the
hogwild update path (`update_path`), PPO, IMPALA and APPO, each with the LSTM (RLlib's default
heads, and for A3C also the MLP heads).

    python benchmarks/clock_check.py                  # every row (about 35 minutes on 2 cores)
    python benchmarks/clock_check.py --rows ff lstm   # some rows
    python benchmarks/clock_check.py --quick          # the suite's check: ff and lstm_no_value_loss, short
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import ray
import torch
import tree
from benchlib import benchmark_parser, emit, parse_and_begin, versions
from ray.rllib.algorithms.appo import APPOConfig
from ray.rllib.algorithms.impala import IMPALAConfig
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.core import DEFAULT_MODULE_ID
from ray.rllib.core.columns import Columns
from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME

import rl_tp
from rl_tp.algorithms import A3CConfig
from rl_tp.algorithms.a3c.env_runner import A3CEnvRunner
from rl_tp.analysis.rollout import restore
from rl_tp.envs import CLOCK_ENV_ID
from rl_tp.envs.clock import DEFAULT_LENGTH, ClockEnv
from rl_tp.models import apply_network_preset
from rl_tp.tp.columns import TP_PREDICTIONS

FF_TRUNK = {"fcnet_hiddens": [64, 64]}
LSTM_TRUNK = {"fcnet_hiddens": [64], "use_lstm": True, "lstm_cell_size": 64, "max_seq_len": 20}
MLP_HEADS = {**LSTM_TRUNK, "head_fcnet_hiddens": [256, 256]}
BIPEDAL_CLOCK = {"noise_features": 23, "actions": "box"}
CONFIG_CLASSES = {"A3C": A3CConfig, "PPO": PPOConfig, "IMPALA": IMPALAConfig, "APPO": APPOConfig}
SMALL_PPO = {"train_batch_size_per_learner": 2000, "minibatch_size": 250, "num_epochs": 4}


@dataclass(frozen=True)
class Row:
    """One clock check: which algorithm (`in_process`: one A3C worker, no Ray), network and settings."""

    algorithm: str = "in_process"
    model_config: dict = field(default_factory=lambda: dict(LSTM_TRUNK))
    training: dict = field(default_factory=dict)
    env_config: dict = field(default_factory=dict)
    network: str = "default"
    num_envs: int = 8
    requests_in_flight: int = 1


ROWS: dict[str, Row] = {
    "ff": Row(model_config=FF_TRUNK),
    "lstm": Row(),
    "lstm_no_value_loss": Row(training={"vf_loss_coeff": 0.0}),
    "lstm_mlp_heads": Row(model_config=MLP_HEADS),
    "paper_bipedal": Row(
        model_config={"box_policy": "softplus_variance"},
        training={"optimizer": "adam_amsgrad"},
        env_config=BIPEDAL_CLOCK,
        network="paper_bipedal",
    ),
    "ray_a3c_k1": Row("A3C", model_config=MLP_HEADS, num_envs=1),
    "ray_a3c_k8": Row("A3C", model_config=MLP_HEADS),
    "ray_a3c_k8_2if": Row("A3C", model_config=MLP_HEADS, requests_in_flight=2),
    "ray_a3c_k8_2if_linear_heads": Row("A3C", requests_in_flight=2),
    "ray_a3c_k1_hogwild": Row("A3C", model_config=MLP_HEADS, training={"update_path": "hogwild"}, num_envs=1),
    "ray_a3c_k8_2if_hogwild": Row(
        "A3C", model_config=MLP_HEADS, training={"update_path": "hogwild"}, requests_in_flight=2
    ),
    "ray_ppo": Row("PPO", training=SMALL_PPO, num_envs=4),
    "ray_impala": Row("IMPALA", num_envs=4),
    "ray_appo": Row("APPO", num_envs=4),
}


@dataclass(frozen=True)
class HeadScore:
    """The TP head on fresh episodes against i/N, and what a linear probe of the same features reaches."""

    corr: float
    r2: float
    feature_abs_mean: float
    probe_r2: float
    probe_weight_norm: float
    head_weight_norm: float


def clock_config(row: Row, seed: int):
    """The row's algorithm on the clock env as the issue ran it: lr 3e-4, linear head, unclipped targets."""
    algorithm = "A3C" if row.algorithm == "in_process" else row.algorithm
    config = (
        CONFIG_CLASSES[algorithm]()
        .environment(CLOCK_ENV_ID, env_config=row.env_config)
        .env_runners(
            num_env_runners=2 if algorithm == "A3C" else 1,
            num_envs_per_env_runner=row.num_envs,
            max_requests_in_flight_per_env_runner=row.requests_in_flight,
        )
        .learners(num_learners=0)
        .rl_module(model_config=row.model_config)
        .training(lr=3e-4, **({"t_max": 20} if algorithm == "A3C" else {}), **row.training)
        .debugging(seed=seed)
    )
    config = apply_network_preset(config, row.network)
    return rl_tp.with_terminal_prediction(config, tp_coeff=0.5, head="linear", clip=False)


def train_in_process(config: A3CConfig, updates: int) -> tuple[Any, int]:
    """One A3C-TP worker whose own learner applies its gradients, `updates` times; its module and env steps."""
    worker = A3CEnvRunner(config=config, worker_index=1, num_workers=1)
    learner = worker.gradient_learner
    learner.fix_mean_episode_length(float(DEFAULT_LENGTH))
    env_steps = 0
    for _ in range(updates):
        result = worker.sample_and_compute_gradients()
        env_steps += result["env_steps"]
        learner.apply_named_gradients(result["gradients"], env_steps_sampled_lifetime=env_steps)
    return learner.module[DEFAULT_MODULE_ID], env_steps


def train_distributed(config, seconds: float) -> tuple[Any, int]:
    """The algorithm on a 2-CPU Ray session for `seconds`; the learner's module as `algo.save()` restores it."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        algo = config.build_algo()
        start, result = time.perf_counter(), {}
        while time.perf_counter() - start < seconds:
            result = algo.train()
        with tempfile.TemporaryDirectory() as folder:
            algo.save(folder)
            module = restore(folder).module
        algo.stop()
        steps = result.get(NUM_ENV_STEPS_SAMPLED_LIFETIME) or result[ENV_RUNNER_RESULTS][NUM_ENV_STEPS_SAMPLED_LIFETIME]
        return module, int(steps)
    finally:
        ray.shutdown()


def _r2(targets: np.ndarray, predictions: np.ndarray) -> float:
    return float(1.0 - np.square(targets - predictions).sum() / np.square(targets - targets.mean()).sum())


def score_head(module, env_config: dict, episodes: int = 5, seed: int = 12345) -> HeadScore:
    """Play `episodes` fresh clock episodes with the module (state carried step by step) and score its TP head."""
    env = ClockEnv(**env_config)
    action_distribution = module.get_exploration_action_dist_cls()
    features, predictions, targets = [], [], []
    initial = module.get_initial_state() if module.is_stateful() else None
    module.eval()
    for episode in range(episodes):
        observation, _ = env.reset(seed=seed + episode)
        state = None if initial is None else tree.map_structure(lambda s: s[None], initial)
        for t in range(DEFAULT_LENGTH):
            obs = torch.from_numpy(observation)[None]
            batch = {Columns.OBS: obs} if state is None else {Columns.OBS: obs[:, None], Columns.STATE_IN: state}
            with torch.no_grad():
                out = module.forward_train(batch)
            feature = out[Columns.EMBEDDINGS].reshape(1, -1)
            features.append(feature[0].numpy())
            predictions.append(float(out[TP_PREDICTIONS].reshape(-1)[0]))
            targets.append(t / DEFAULT_LENGTH)
            state = None if state is None else out[Columns.STATE_OUT]
            logits = out[Columns.ACTION_DIST_INPUTS].reshape(1, -1)
            action = action_distribution.from_logits(logits).sample()[0].numpy()
            observation, *_ = env.step(action)
    features, predictions, targets = np.stack(features), np.array(predictions), np.array(targets)
    design = np.c_[features, np.ones(len(features))]
    probe = np.linalg.lstsq(design, targets, rcond=None)[0]
    return HeadScore(
        corr=float(np.corrcoef(predictions, targets)[0, 1]),
        r2=_r2(targets, predictions),
        feature_abs_mean=float(np.abs(features).mean()),
        probe_r2=_r2(targets, design @ probe),
        probe_weight_norm=float(np.linalg.norm(probe[:-1])),
        head_weight_norm=float(module.tp_head.weight.detach().norm()),
    )


def measure_row(name: str, updates: int, seconds: float, num_envs: int | None, seed: int) -> dict:
    row = ROWS[name]
    if num_envs is not None:
        row = dataclasses.replace(row, num_envs=num_envs)
    torch.manual_seed(seed)
    algorithm_config = clock_config(row, seed)
    start = time.perf_counter()
    if row.algorithm == "in_process":
        module, env_steps = train_in_process(algorithm_config, updates)
    else:
        module, env_steps = train_distributed(algorithm_config, seconds)
    trained_s = time.perf_counter() - start
    torch.manual_seed(seed)
    score = score_head(module, row.env_config)
    budget = {"updates": updates} if row.algorithm == "in_process" else {"seconds": seconds}
    config = {"row": name, **budget, "seed": seed, **dataclasses.asdict(row), "tp_coeff": 0.5}
    figures = {"env_steps": env_steps, "train_s": trained_s, **dataclasses.asdict(score)}
    return emit("clock_check", config, figures, versions(["ray", "torch"]))


def main() -> None:
    parser = benchmark_parser(__doc__, "the ff and lstm_no_value_loss rows, 600 updates at K=4 (the suite's check)")
    parser.add_argument("--rows", nargs="+", choices=sorted(ROWS), help="rows to run (default: all)")
    parser.add_argument("--updates", type=int, default=4000, help="updates of each in-process row")
    parser.add_argument("--seconds", type=float, default=120.0, help="training time of each distributed row")
    parser.add_argument("--num-envs", type=int, help="K of every row (default: each row's own)")
    parser.add_argument("--seed", type=int, default=0)
    args = parse_and_begin(parser)
    torch.set_num_threads(1)
    if args.quick:
        rows, updates, num_envs = ["ff", "lstm_no_value_loss"], 600, 4
    else:
        rows, updates, num_envs = args.rows or list(ROWS), args.updates, args.num_envs
    records = [measure_row(name, updates, args.seconds, num_envs, args.seed) for name in rows]
    print(f"\n{'row':<20} {'env steps':>10} {'head corr':>10} {'head R^2':>9} {'|feature|':>10} {'probe R^2':>10}")
    for record in records:
        f = record["figures"]
        print(
            f"{record['config']['row']:<20} {f['env_steps']:>10} {f['corr']:>10.3f} {f['r2']:>9.3f} "
            f"{f['feature_abs_mean']:>10.3f} {f['probe_r2']:>10.3f}"
        )


if __name__ == "__main__":
    main()
