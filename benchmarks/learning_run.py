"""Running the studies of `benchmarks/learning.py`: the small tasks' A3C vs A3C-TP, or one frozen study file.

Both go through the project's own runner (`python -m rl_tp.tune`) in a child process and are read
back with the analysis library, so what is measured is what a user's `rl-tp tune` would run. A
frozen study is then reported by `learning_score` (one setting) or `learning_games` (several).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import yaml
from benchlib import emit, versions
from learning_games import settings_report
from learning_score import REPO, fmt, number, return_report, win_rate_report

from rl_tp.analysis import outcomes
from rl_tp.analysis.study import finished_only, load_results
from rl_tp.analysis.summary import summarize, trial_scores
from rl_tp.study.source import read_study_yaml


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
RETURN_WINDOW = 100
"""Episodes in the return moving average of a study reported by return."""
TASK_FIGURES = (
    "steps_to_threshold_mean", "steps_to_threshold_ci_low", "steps_to_threshold_ci_high",
    "auc_mean", "auc_ci_low", "auc_ci_high", "final_return_mean",
    "auc_diff", "auc_diff_ci_low", "auc_diff_ci_high", "auc_p_value",
)  # fmt: skip
"""The figures of a small task's arm (a threshold never reached is null)."""


def study_file(name: str, task: Task, seeds: int, env_steps: int, directory: Path) -> Path:
    """Write the study file of one small task: A3C with tp_coeff 0 and 0.5 over `seeds` seeds."""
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
        "report": {"threshold": task.threshold, "window": WINDOW},  # So `rl-tp analyze` scores it alike.
    }
    path = directory / f"{name}.yaml"
    path.write_text(yaml.safe_dump(study))
    return path


def small_tasks(args: argparse.Namespace) -> None:
    """Run A3C vs A3C-TP on each small task and print per task and arm the steps to threshold and the AUC."""
    tasks, seeds = (["cartpole"], 2) if args.quick else (args.tasks, args.seeds)
    package_versions = versions(["ray", "torch"])
    storage = args.storage_path or Path(tempfile.mkdtemp(prefix="rl_tp_learning_"))
    stamp = time.strftime("%Y%m%d-%H%M%S")
    rows = []
    for task in tasks:
        env_steps = 1_500 if args.quick else TASKS[task].env_steps
        config_path = study_file(task, TASKS[task], seeds, env_steps, storage)
        name = f"learning-{task}-{stamp}"
        command = [sys.executable, "-m", "rl_tp.tune", str(config_path), "--storage-path", str(storage), "--name", name]
        command.append("--no-dashboard")  # A study of minutes in a temp folder: nobody watches it.
        if subprocess.run(command, stdout=subprocess.DEVNULL).returncode != 0:
            sys.exit(f"learning.py: the {task} study failed; its trials' error.txt files are under {storage / name}")
        study = load_results(storage / name)
        table = summarize(trial_scores(study, WINDOW))  # The threshold: the study file's report.threshold.
        for _, row in table.iterrows():
            figures = {key: number(row[key]) for key in TASK_FIGURES}
            config = {
                "task": task, "algorithm": "A3C", "tp_coeff": float(row["tp_coeff"]), "seeds": int(row["seeds"]),
                "env_steps_per_trial": env_steps, "threshold": TASKS[task].threshold, "window": WINDOW,
                "reached_threshold": row["reached_threshold"], "verdict": row["verdict"],
            }  # fmt: skip
            rows.append((config, figures))
            emit("learning_efficiency", config, figures, package_versions)
    print()
    print(f"{'task':<22} {'tp':>4} {'seeds':>5} {'reached':>7} {'steps to threshold':>20} {'AUC':>10}  verdict")
    for config, f in rows:
        print(
            f"{config['task']:<22} {config['tp_coeff']:>4} {config['seeds']:>5} {config['reached_threshold']:>7} "
            f"{fmt(f['steps_to_threshold_mean'], '{:,.0f}'):>20} {fmt(f['auc_mean'], '{:.1f}'):>10}  "
            f"{config['verdict']}"
        )


def frozen_study(args: argparse.Namespace) -> None:
    """Run (or resume, or only re-read) a frozen study file and report it by win rate or by return."""
    path = args.study.resolve()
    data, _ = read_study_yaml(path)  # A missing file or one that is not a YAML mapping: StudyError, in one line.
    name = args.name or data.get("name") or path.stem
    storage = (args.storage_path or REPO / "results").resolve()
    if not args.analyse_only:
        command = [sys.executable, "-m", "rl_tp.tune", str(path), "--storage-path", str(storage)]
        command += ["--name", args.name] if args.name else []
        if subprocess.run(command + (["--resume"] if args.resume else [])).returncode != 0:
            sys.exit(f"learning.py: the study {path} did not finish; continue it with --resume")
    study = finished_only(load_results(storage / name))
    if study.trials.empty:
        sys.exit(f"learning.py: {storage / name} has no finished trial to report yet; continue it with --resume")
    if study.episodes.empty:
        sys.exit(f"learning.py: {storage / name} has no episodes to report")
    for problem in study.problems:
        print(f"learning.py: note: {problem}", file=sys.stderr)
    if not outcomes.games(study.episodes).empty:
        return win_rate_report(study, name, path, args)
    window = args.window or study.reporting.window or RETURN_WINDOW
    scores = trial_scores(study, window, threshold=args.threshold)  # None: the study file's report.threshold.
    if scores["setting"].nunique() > 1:
        return settings_report(study, scores, name, path, window, args)
    if args.random_scores is not None:
        print("learning.py: note: --random-scores is used only by a study of several settings", file=sys.stderr)
    return return_report(study, scores, name, path, window, args)
