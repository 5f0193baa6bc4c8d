"""The driver is interrupted (SIGINT, then SIGTERM while it shuts down) during a 4-trial study; `--resume` finishes it.

Real study runner in a subprocess. Afterwards every trial has run to the end,
trials that had finished before the interrupt are untouched, and every
trial's `progress.csv` and `episodes.csv` have no gaps and no duplicate rows.
"""

import signal
import time
from pathlib import Path

import pytest

from tests.reliability.conftest import check_no_gaps_no_duplicates, run_runner, start_runner
from tests.study_files import finished_progress, small_batches, study_in_tmp, tiny_study, trial_dirs
from tests.waiting import wait_until

BATCH = 256
ITERATIONS = 5
TRIALS = 4

STUDY = tiny_study(
    "interrupted",
    stop={"env_steps": BATCH * ITERATIONS},
    checkpoint={"frequency": 1, "keep": 2},
    rllib=small_batches(BATCH, 128),
)


def checkpointed_unfinished(study_dir: Path, done: dict) -> list:
    return [p for p in study_dir.iterdir() if p.is_dir() and p.name not in done and list(p.glob("checkpoint_*"))]


@pytest.fixture(scope="module")
def interrupted_and_resumed(tmp_path_factory):
    config, storage, study_dir = study_in_tmp(tmp_path_factory, STUDY, "interrupted")
    facts = {"study_dir": study_dir}
    with start_runner(config, "--storage-path", storage) as runner:
        # Interrupt once a trial has finished and another is part-way (it has a checkpoint).
        # Not required: if the run ends first, the tests below say what was missing.
        wait_until(
            lambda: (
                study_dir.exists()
                and (done := finished_progress(study_dir))
                and checkpointed_unfinished(study_dir, done)
            ),
            240,
            "a finished trial and a checkpointed unfinished one",
            process=runner.process,
            required=False,
        )
        facts["finished_before"] = finished_progress(study_dir)
        runner.process.send_signal(signal.SIGINT)
        time.sleep(1.0)
        facts["sigterm_sent"] = runner.process.poll() is None
        if facts["sigterm_sent"]:
            runner.process.send_signal(signal.SIGTERM)
        facts["status"] = runner.wait(timeout=120)
    facts["output"] = runner.output()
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
    trials = trial_dirs(facts["study_dir"])
    assert len(trials) == TRIALS
    for trial_dir in trials:
        progress = check_no_gaps_no_duplicates(trial_dir, last_iteration=ITERATIONS)
        assert progress[-1]["done"] == "True"
        for row in progress:
            assert float(row["env_runners/num_env_steps_sampled_lifetime"]) == BATCH * int(row["training_iteration"])


def test_resume_leaves_finished_trials_untouched(interrupted_and_resumed):
    facts = interrupted_and_resumed
    for name, progress in facts["finished_before"].items():
        assert (facts["study_dir"] / name / "progress.csv").read_text() == progress
