"""The driver is interrupted (SIGINT, then SIGTERM while it shuts down) during a 4-trial study; `--resume` finishes it.

Real study runner in a subprocess. Afterwards every trial has run to the end,
trials that had finished before the interrupt are untouched, and every
trial's `progress.csv` and `episodes.csv` have no gaps and no duplicate rows.
"""

import signal
import subprocess
import textwrap
import threading
import time
from pathlib import Path

import pytest

from tests.reliability.conftest import REPO, check_no_gaps_no_duplicates, run_runner, runner_command, runner_env
from tests.study_files import finished_progress

BATCH = 256
ITERATIONS = 5
TRIALS = 4

STUDY = textwrap.dedent(
    f"""\
    name: interrupted
    algorithm: PPO
    env:
      id: CartPole-v1
    tp:
      coeff: {{grid_search: [0.0, 0.5]}}
    seeds: [0, 1]
    stop:
      env_steps: {BATCH * ITERATIONS}
    resources:
      env_runners: 0
      cpus_per_trial: 1
    checkpoint:
      frequency: 1
      keep: 2
    rllib:
      training: {{train_batch_size_per_learner: {BATCH}, minibatch_size: 128, num_epochs: 1}}
    """
)


def checkpointed_unfinished(study_dir: Path, done: dict) -> list:
    return [p for p in study_dir.iterdir() if p.is_dir() and p.name not in done and list(p.glob("checkpoint_*"))]


@pytest.fixture(scope="module")
def interrupted_and_resumed(tmp_path_factory):
    root = tmp_path_factory.mktemp("interrupt")
    config = root / "interrupted.yaml"
    config.write_text(STUDY)
    storage = root / "results"
    study_dir = storage / "interrupted"
    process = subprocess.Popen(
        runner_command(config, "--storage-path", storage), cwd=REPO, env=runner_env(),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    output = []
    reader = threading.Thread(target=lambda: output.extend(process.stdout), daemon=True)
    reader.start()
    facts = {"study_dir": study_dir}
    try:
        deadline = time.time() + 240
        # Interrupt once a trial has finished and another is part-way (it has a checkpoint).
        while time.time() < deadline and process.poll() is None:
            done = finished_progress(study_dir) if study_dir.exists() else {}
            if done and checkpointed_unfinished(study_dir, done):
                break
            time.sleep(0.2)
        facts["finished_before"] = finished_progress(study_dir)
        process.send_signal(signal.SIGINT)
        time.sleep(1.0)
        facts["sigterm_sent"] = process.poll() is None
        if facts["sigterm_sent"]:
            process.send_signal(signal.SIGTERM)
        facts["status"] = process.wait(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    reader.join(timeout=10)
    facts["output"] = "".join(output)
    facts["resumed"] = run_runner(config, "--storage-path", storage, "--resume", timeout=300)
    return facts


def test_interrupt_leaves_unfinished_trials(interrupted_and_resumed):
    facts = interrupted_and_resumed
    assert facts["status"] != 0, facts["output"][-3000:]
    assert facts["sigterm_sent"], "the runner exited on SIGINT before SIGTERM could be sent"
    assert 1 <= len(facts["finished_before"]) < TRIALS, facts["output"][-3000:]


def test_resume_finishes_every_trial_without_gaps_or_duplicates(interrupted_and_resumed):
    facts = interrupted_and_resumed
    resumed = facts["resumed"]
    assert resumed.returncode == 0, resumed.stdout[-3000:] + resumed.stderr[-3000:]
    trial_dirs = sorted(p for p in facts["study_dir"].iterdir() if p.is_dir())
    assert len(trial_dirs) == TRIALS
    for trial_dir in trial_dirs:
        progress = check_no_gaps_no_duplicates(trial_dir, last_iteration=ITERATIONS)
        assert progress[-1]["done"] == "True"
        for row in progress:
            assert float(row["env_runners/num_env_steps_sampled_lifetime"]) == BATCH * int(row["training_iteration"])


def test_resume_leaves_finished_trials_untouched(interrupted_and_resumed):
    facts = interrupted_and_resumed
    for name, progress in facts["finished_before"].items():
        assert (facts["study_dir"] / name / "progress.csv").read_text() == progress
