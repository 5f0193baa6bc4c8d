"""Learning efficiency: A3C vs A3C-TP over seeds on small episodic tasks that train in minutes.

For each task it writes a study file, runs it with the project's own runner
(`python -m rl_tp.tune`), reads it back with the analysis library and prints,
per task and TP coefficient, env steps to a return threshold and the area
under the learning curve, each as mean over seeds with a 95% bootstrap
interval, plus the TP-vs-baseline difference, its interval and a Welch p-value.
It is not part of CI (it takes tens of minutes); `--quick` (CartPole, 2 seeds,
a few thousand steps) is, to check the output.

    python benchmarks/learning.py [--seeds 5] [--storage-path DIR]
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import yaml
from benchlib import emit, versions

from rl_tp.analysis.study import load_study
from rl_tp.analysis.summary import summarize, trial_scores


class Task(NamedTuple):
    """A small episodic task: what to train on, with which network, and what counts as learned."""

    env_id: str
    env_config: dict
    network: str
    threshold: float  # return the smoothed learning curve must reach
    env_steps: int  # per trial


TASKS = {
    "cartpole": Task("CartPole-v1", {}, "default", 100.0, 60_000),
    "acrobot": Task("Acrobot-v1", {}, "default", -150.0, 60_000),
    "pommerman_6x6_static": Task(
        "rl_tp/MiniPommerman-v0",
        {"opponent": "static", "board_size": 6, "num_rigid": 4, "num_wood": 4, "num_items": 2},
        "paper_pommerman",  # RLlib has no default CNN for 22 x 6 x 6 feature planes.
        0.5,
        60_000,
    ),
}
WINDOW = 20
LEARNING_RATE = 1e-3  # The paper's 1e-4 is tuned for Atari-length runs.


def study_file(name: str, task: Task, seeds: int, env_steps: int, directory: Path) -> Path:
    study = {
        "name": name,
        "algorithm": "A3C",
        "env": {"id": task.env_id, "config": task.env_config} if task.env_config else {"id": task.env_id},
        "network": task.network,
        "tp": {"coeff": {"grid_search": [0.0, 0.5]}},
        "seeds": list(range(seeds)),
        "stop": {"env_steps": env_steps},
        "resources": {"env_runners": 1, "cpus_per_trial": 1},
        "checkpoint": {"frequency": 0, "keep": 1},
        "rllib": {"training": {"lr": LEARNING_RATE}, "reporting": {"min_time_s_per_iteration": 2}},
    }
    path = directory / f"{name}.yaml"
    path.write_text(yaml.safe_dump(study))
    return path


def _fmt(value, pattern: str) -> str:
    return "-" if value is None else pattern.format(value)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="CartPole, 2 seeds, a few thousand steps")
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--storage-path", type=Path, default=None, help="keep the studies here (default: a temp dir)")
    args = parser.parse_args()
    tasks, seeds = (["cartpole"], 2) if args.quick else (args.tasks, args.seeds)
    package_versions = versions(["ray", "torch"])
    storage = args.storage_path or Path(tempfile.mkdtemp(prefix="rl_tp_learning_"))
    stamp = time.strftime("%Y%m%d-%H%M%S")
    rows = []
    for task in tasks:
        env_steps = 4_000 if args.quick else TASKS[task].env_steps
        config_path = study_file(task, TASKS[task], seeds, env_steps, storage)
        name = f"learning-{task}-{stamp}"
        command = [sys.executable, "-m", "rl_tp.tune", str(config_path), "--storage-path", str(storage), "--name", name]
        if subprocess.run(command, stdout=subprocess.DEVNULL).returncode != 0:
            sys.exit(f"learning.py: the {task} study failed; its trials' error.txt files are under {storage / name}")
        study = load_study(storage / name)
        table = summarize(trial_scores(study, WINDOW, threshold=TASKS[task].threshold))
        for _, row in table.iterrows():
            figures = {  # Non-finite (e.g. a threshold never reached) is reported as null.
                key: float(row[key]) if math.isfinite(float(row[key])) else None
                for key in (
                    "steps_to_threshold_mean", "steps_to_threshold_ci_low", "steps_to_threshold_ci_high",
                    "auc_mean", "auc_ci_low", "auc_ci_high", "final_return_mean",
                    "auc_diff", "auc_diff_ci_low", "auc_diff_ci_high", "auc_p_value",
                )
            }
            config = {"task": task, "algorithm": "A3C", "tp_coeff": float(row["tp_coeff"]), "seeds": int(row["seeds"]),
                      "env_steps_per_trial": env_steps, "threshold": TASKS[task].threshold, "window": WINDOW,
                      "reached_threshold": row["reached_threshold"], "verdict": row["verdict"]}
            rows.append((config, figures))
            emit("learning_efficiency", config, figures, package_versions)
    print()
    print(f"{'task':<22} {'tp':>4} {'seeds':>5} {'reached':>7} {'steps to threshold':>20} {'AUC':>10}  verdict")
    for config, f in rows:
        print(f"{config['task']:<22} {config['tp_coeff']:>4} {config['seeds']:>5} {config['reached_threshold']:>7} "
              f"{_fmt(f['steps_to_threshold_mean'], '{:,.0f}'):>20} {_fmt(f['auc_mean'], '{:.1f}'):>10}  {config['verdict']}")


if __name__ == "__main__":
    main()
