"""Synthetic study folders in the runner's layout, with returns we choose, one real tiny study and a real tiny
PPO + TP checkpoint."""

import csv
import json
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
import pytest

EPISODES_HEADER = ["trial", "training_iteration", "env_steps", "wall_time_s", "episode_return", "episode_length"]
TP_METRICS = ["tp_loss", "tp_prediction_mean", "tp_target_mean", "tp_episode_len_mean", "tp_prediction_target_corr"]


def write_trial(
    study_dir: Path,
    index: int,
    returns: Iterable[float],
    *,
    coeff: float,
    seed: int,
    env_id: str = "CartPole-v1",
    env_config: dict = None,
    algorithm: str = "A3C",
    episodes_per_iteration: int = 5,
    steps_per_iteration: int = 100,
    done: bool | None = None,
) -> Path:
    """One trial folder: params.json as the runner writes it, episodes.csv, progress.csv with TP metrics.

    `done` adds Tune's `done` column, false on every row but the last, which gets `done`.
    """
    name = f"{algorithm}_{env_id.replace('/', '-')}_abcde_{index:05d}_{index}_seed={seed},coeff={coeff:.4f}"
    trial_dir = study_dir / name
    trial_dir.mkdir(parents=True)
    params = {
        "algorithm": algorithm,
        "env": {"id": env_id, "config": env_config or {}},
        "network": "default",
        "resources": {"env_runners": 1},
        "rllib": {"training": {"lr": 0.001}},
        "seed": seed,
        "tp": {"coeff": coeff, "clip": True, "estimator": "mean", "window": 100},
    }
    (trial_dir / "params.json").write_text(json.dumps(params))
    returns = list(returns)
    iterations = int(np.ceil(len(returns) / episodes_per_iteration))
    with (trial_dir / "episodes.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(EPISODES_HEADER)
        for i, value in enumerate(returns):
            iteration = i // episodes_per_iteration + 1
            writer.writerow([name[:27], iteration, iteration * steps_per_iteration, iteration * 1.5, value, 10])
    with (trial_dir / "progress.csv").open("w", newline="") as handle:
        columns = [
            "training_iteration",
            "env_runners/num_env_steps_sampled_lifetime",
            "time_total_s",
            "env_runners/episode_return_mean",
        ]
        columns += [f"learners/default_policy/{m}" for m in TP_METRICS]
        writer = csv.writer(handle)
        writer.writerow(columns + (["done"] if done is not None else []))
        for iteration in range(1, iterations + 1):
            chunk = returns[(iteration - 1) * episodes_per_iteration : iteration * episodes_per_iteration]
            tp = [1.0 / iteration, 0.5, 0.5, 20.0, 1 - 1.0 / iteration] if coeff else [float("nan")] * 5
            row = [iteration, iteration * steps_per_iteration, iteration * 1.5, float(np.mean(chunk)), *tp]
            writer.writerow(row + ([done and iteration == iterations] if done is not None else []))
    return trial_dir


@pytest.fixture
def make_study(tmp_path) -> Callable[..., Path]:
    """`make_study({(coeff, seed): returns, ...}, env_id=...)` -> a study folder; call again to add environments."""
    study_dir = tmp_path / "results" / "synthetic"
    counter = iter(range(10_000))

    def make(trials: dict, **kwargs) -> Path:
        study_dir.mkdir(parents=True, exist_ok=True)
        for (coeff, seed), returns in trials.items():
            write_trial(study_dir, next(counter), returns, coeff=coeff, seed=seed, **kwargs)
        return study_dir

    return make


@pytest.fixture(scope="module")
def save_ppo_tp(ray_session) -> Callable[[Path], Path]:
    """`save_ppo_tp(path)` -> path: a tiny PPO + TP CartPole algorithm, trained for one iteration, saved there."""

    def save(path: Path) -> Path:
        from ray.rllib.algorithms.ppo import PPOConfig

        import rl_tp

        config = (
            PPOConfig()
            .environment("CartPole-v1")
            .env_runners(num_env_runners=0)
            .training(train_batch_size_per_learner=256, minibatch_size=128, num_epochs=1)
        )
        algo = rl_tp.with_terminal_prediction(config, tp_coeff=0.5).build_algo()
        try:
            algo.train()
            algo.save_to_path(str(path))
        finally:
            algo.stop()
        return path

    return save


@pytest.fixture(scope="session")
def tiny_study(quickstart_study) -> Path:
    """The suite's real tiny quickstart study (see tests/conftest.py), which must have succeeded."""
    run, study_dir = quickstart_study
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    return study_dir
