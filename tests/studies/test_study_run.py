"""A real tiny study through `python -m rl_tp.tune`: dashboard, episodes.csv, TP metrics, two interrupts, resume.

One study (PPO on CartPole, 2 TP coefficients x 2 seeds, a few iterations) is
started as a subprocess. While it runs, the dashboard's HTTP API is asked for
the run's actors; once one trial has finished the run is interrupted with
SIGINT (Ctrl-C). A `--resume` is then interrupted the hard way, SIGINT and
then SIGTERM while the driver shuts down, once a trial is part-way; a second
`--resume` completes the study. The tests below inspect what that left on disk:
every trial ran to the end, trials that had finished before an interrupt are
untouched, and no `progress.csv` or `episodes.csv` has a gap or a duplicate row.
"""

import functools
import json
import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from rl_tp.analysis.study import load_results
from rl_tp.recording.code_record import TP_COEFF_UNITS, read_code_record, rl_tp_commit
from tests.study_files import (
    CliProcess,
    check_no_gaps_no_duplicates,
    finished_progress,
    finished_trials,
    read_csv,
    run_cli,
    small_batches,
    study_in_tmp,
    tiny_study,
)
from tests.timescale import scaled
from tests.waiting import Deadline, wait_until

REPO = Path(__file__).resolve().parents[2]
RAY_CLI = Path(sys.executable).parent / "ray"
# Long enough that the baseline trials still run at the interrupt that follows the first finished
# trial (~15 s of training per trial here). The metrics agent's gauges are looked for until then.
ITERATIONS = 25
TRIALS = 4
BATCH = 256

STUDY = tiny_study(
    "tiny",
    coeff="{grid_search: [0.5, 0.0]}",  # TP trials first: their gauges are checked while they run
    stop={"iterations": ITERATIONS},
    checkpoint={"frequency": 1, "keep": 2},
    rllib={**small_batches(BATCH, 128), "reporting": {"min_time_s_per_iteration": 0}},
)
STUDY_ALGORITHM = "PPO"  # tiny_study's
SECONDS_TO_FIRST_FINISHED_TRIAL = 420
SECONDS_FOR_GAUGES = 90
SERVED_TP_LOSS = re.compile(r"ray_rl_tp_tp_loss\{")
"""The gauge `rl_tp_tp_loss` as the node serves it: Ray's prefix and no unit suffix. The OpenTelemetry
Prometheus exporter pinned in pyproject.toml (0.67) maps Ray's unit "1" to no suffix; 0.42b0 appended `_1`
(docs/studies.md), and a name with it fails the test below."""
SECONDS_TO_PART_WAY = 240


@functools.lru_cache(maxsize=1)
def auth_token() -> str:
    """The token the way the runner's printed instructions tell users to get it."""
    return subprocess.run([str(RAY_CLI), "get-auth-token"], capture_output=True, text=True).stdout.strip()


def get(url: str) -> bytes:
    token = auth_token()
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    with urllib.request.urlopen(urllib.request.Request(url, headers=headers), timeout=scaled(10)) as response:
        return response.read()


def dashboard_actor_names(url: str) -> list:
    payload = json.loads(get(f"{url}/api/v0/actors?limit=1000"))
    return [actor.get("name") or "" for actor in payload["data"]["result"]["result"]]


def tp_gauge_lines(url: str) -> list:
    """`rl_tp_*` lines of the node's Prometheus endpoint, found through the dashboard's node API."""
    nodes = json.loads(get(f"{url}/nodes?view=summary"))
    ports = re.findall(r'"metricsExportPort": (\d+)', json.dumps(nodes))
    if not ports:  # The node has not reported its metrics port yet.
        return []
    text = get(f"http://127.0.0.1:{ports[0]}/metrics").decode()
    return [line for line in text.splitlines() if line.startswith("ray_rl_tp_")]


def if_any(items: list, condition) -> list:
    """`items` if one of them meets `condition`, else an empty list (not there yet)."""
    return items if any(condition(item) for item in items) else []


def rows_so_far(study_dir: Path) -> dict:
    """Each trial's number of progress.csv rows, by trial folder name (0 for a trial with no file yet)."""
    return {p.parent.name: len(read_csv(p)) for p in study_dir.glob("*/progress.csv")}


def interrupt_a_resume_hard(argv: list, study_dir: Path) -> dict:
    """`--resume`, then SIGINT and, while the driver shuts down, SIGTERM, once an unfinished trial is part-way.

    Part-way: it has at least two more iterations (each checkpointed) than when this resume began.
    """
    before = rows_so_far(study_dir)

    def part_way():
        done = {p.name for p in finished_trials(study_dir)}
        now = rows_so_far(study_dir)
        return [name for name, rows in now.items() if name not in done and rows >= before.get(name, 0) + 2]

    facts = {}
    with CliProcess(*argv, "--resume", "--no-dashboard") as cli:
        # Not required: if this resume finishes first, the test below says what was missing.
        facts["part_way"] = wait_until(
            part_way,
            SECONDS_TO_PART_WAY,
            "an unfinished trial two iterations further",
            interval_s=0.3,
            process=cli.process,
            required=False,
        )
        facts["finished_before_hard_interrupt"] = finished_progress(study_dir)
        cli.process.send_signal(signal.SIGINT)
        time.sleep(1.0)
        facts["sigterm_sent"] = cli.process.poll() is None
        if facts["sigterm_sent"]:
            cli.process.send_signal(signal.SIGTERM)
        facts["hard_status"] = cli.wait(timeout=120)
    facts["hard_output"] = cli.output()
    return facts


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    config, storage, study_dir = study_in_tmp(tmp_path_factory, STUDY, "tiny")
    argv = [config, "--storage-path", storage]
    facts = {"study_dir": study_dir, "config": config, "storage": storage}
    with CliProcess(*argv) as cli:
        # One budget for the whole run up to the interrupt; every step retries what is not up yet
        # (the dashboard or the metrics agent refusing connections on a loaded machine).
        deadline = Deadline(SECONDS_TO_FIRST_FINISHED_TRIAL)
        facts["url"] = wait_until(
            lambda: next((line.split()[-1] for line in list(cli.lines) if line.startswith("Ray dashboard: ")), None),
            deadline,
            "the runner to print the dashboard address",
            process=cli.process,
        )
        facts["actor_names"] = wait_until(
            lambda: if_any(dashboard_actor_names(facts["url"]), lambda name: name.startswith("tp_tracker_")),
            deadline,
            "a tp_tracker_ actor in the dashboard's actor list",
            interval_s=1,
            process=cli.process,
        )
        # Not required, and bounded: the gauges are looked for only until the first trial finishes
        # (a slow metrics agent fails only the gauge test, with what was seen), so that the
        # interrupt below still finds unfinished trials however long the agent takes to listen.
        seen_gauges: list = []

        def gauges_or_a_finished_trial():
            if finished_trials(study_dir):
                return True
            seen_gauges[:] = tp_gauge_lines(facts["url"])
            return any(SERVED_TP_LOSS.match(line) for line in seen_gauges)

        wait_until(
            gauges_or_a_finished_trial,
            deadline.at_most(SECONDS_FOR_GAUGES),
            f"a {SERVED_TP_LOSS.pattern} gauge on the node's metrics endpoint",
            interval_s=0.5,
            process=cli.process,
            required=False,
        )
        facts["gauges"] = seen_gauges
        wait_until(
            lambda: finished_trials(study_dir), deadline, "a finished trial", interval_s=0.3, process=cli.process
        )
        cli.process.send_signal(signal.SIGINT)
        facts["interrupted_status"] = cli.wait(timeout=180)
    facts["interrupted_output"] = cli.output()
    # Read once the run has exited, from the files the analysis reads: a trial may still finish
    # between the wait above and the moment Tune acts on the signal, so a snapshot taken before
    # the SIGINT could hold one finished trial fewer than the analysis reads after it.
    facts["finished_at_interrupt"] = finished_progress(study_dir)
    trials = load_results(study_dir).trials
    facts["read_as_finished_at_interrupt"] = sorted(trials.loc[trials["finished"].map(bool), "trial"])
    facts["read_as_unfinished_at_interrupt"] = int(trials["finished"].map(lambda value: value is False).sum())
    facts.update(interrupt_a_resume_hard(argv, study_dir))
    # The dashboard is looked at in the first run only; the resumes start Ray without it.
    facts["resumed"] = run_cli(*argv, "--resume", "--no-dashboard", timeout=400)
    facts["trial_dirs"] = sorted(p.parent for p in study_dir.glob("*/params.json"))
    return facts


def test_dashboard_is_on_loopback_and_lists_the_tp_tracker(study):
    assert study["url"].startswith("http://127.0.0.1:")
    assert "ray get-auth-token" in study["interrupted_output"] and "ssh -N -L" in study["interrupted_output"]
    trackers = [n for n in study["actor_names"] if n.startswith("tp_tracker_")]
    assert trackers, study["actor_names"]
    assert all(n.startswith("tp_tracker_PPO_CartPole-v1_") for n in trackers), trackers


def test_tp_metrics_are_ray_gauges_on_the_metrics_endpoint(study):
    losses = [line for line in study["gauges"] if SERVED_TP_LOSS.match(line)]
    assert losses, study["gauges"]
    assert all('module="default_policy"' in line and 'trial="PPO_CartPole-v1_' in line for line in losses)
    assert all(float(line.rsplit(" ", 1)[1]) >= 0.0 for line in losses)
    exported = {line.split("{", 1)[0] for line in study["gauges"] if not line.startswith("#")}
    assert {"ray_rl_tp_tp_loss", "ray_rl_tp_tp_prediction_mean", "ray_rl_tp_tp_target_mean"} <= exported
    assert not [name for name in exported if name.endswith("_1")], exported


def test_interrupt_stops_with_a_resume_hint(study):
    assert study["interrupted_status"] == 1, study["interrupted_output"][-3000:]
    rl_tp = Path(
        os.path.relpath(Path(sys.executable).parent / "rl-tp", REPO)
    )  # The exact command, for a fresh shell in REPO.
    assert f"{rl_tp} tune {study['config']} --resume --storage-path {study['storage']}" in study["interrupted_output"]
    assert 1 <= len(study["finished_at_interrupt"]) < TRIALS, "the interrupt must leave unfinished trials"
    # The analysis reads the same trials as finished (so benchmarks/learning.py scores only those).
    assert study["read_as_finished_at_interrupt"] == sorted(study["finished_at_interrupt"])
    # ... and the runner's summary scores only those, saying how many it left out.
    left_out = study["read_as_unfinished_at_interrupt"]
    assert (f"summary: {left_out} unfinished trial(s) left out" in study["interrupted_output"]) == (left_out > 0)


def test_sigterm_during_the_shutdown_of_an_interrupted_resume_stops_it(study):
    assert study["part_way"], "the resumed run finished before a trial was part-way: " + study["hard_output"][-3000:]
    assert study["sigterm_sent"], "the runner exited on SIGINT before SIGTERM could be sent"
    assert study["hard_status"] != 0, study["hard_output"][-3000:]
    assert len(study["finished_before_hard_interrupt"]) < TRIALS, "the interrupt must leave unfinished trials"


def test_resume_completes_every_trial_without_gaps_or_duplicates(study):
    resumed = study["resumed"]
    assert resumed.returncode == 0, resumed.stdout[-3000:] + resumed.stderr[-3000:]
    assert len(study["trial_dirs"]) == TRIALS
    for trial_dir in study["trial_dirs"]:
        rows = check_no_gaps_no_duplicates(trial_dir, last_iteration=ITERATIONS)
        assert rows[-1]["done"] == "True"
        for row in rows:
            assert float(row["env_runners/num_env_steps_sampled_lifetime"]) == BATCH * int(row["training_iteration"])


@pytest.mark.parametrize("interrupt", ["finished_at_interrupt", "finished_before_hard_interrupt"])
def test_resume_reruns_nothing_that_had_finished(study, interrupt):
    for name, progress in study[interrupt].items():
        assert (study["study_dir"] / name / "progress.csv").read_text() == progress


def test_episodes_csv_records_every_episode_once(study):
    for trial_dir in study["trial_dirs"]:
        episodes = read_csv(trial_dir / "episodes.csv")
        assert list(episodes[0]) == [
            "trial",
            "training_iteration",
            "env_steps",
            "wall_time_s",
            "episode_return",
            "episode_length",
            "outcome",
        ]
        assert {row["outcome"] for row in episodes} == {""}  # CartPole reports no winner
        assert {row["trial"] for row in episodes} == {episodes[0]["trial"]} and trial_dir.name.startswith(
            episodes[0]["trial"]
        )
        iterations = [int(row["training_iteration"]) for row in episodes]
        assert iterations == sorted(iterations), "a replayed iteration's episodes were written twice"
        assert set(iterations) <= set(range(1, ITERATIONS + 1))
        for row in episodes:
            # CartPole pays 1 per step: an episode's return is its length.
            assert float(row["episode_return"]) == float(row["episode_length"])
            assert 1 <= int(row["episode_length"]) <= 500
            assert float(row["env_steps"]) == BATCH * int(row["training_iteration"])
            assert float(row["wall_time_s"]) > 0
        # Every episode RLlib counted in an iteration is in the file, and no other.
        progress = {int(r["training_iteration"]): r for r in read_csv(trial_dir / "progress.csv")}
        for iteration, row in progress.items():
            if row["env_runners/num_episodes"]:
                assert iterations.count(iteration) == int(float(row["env_runners/num_episodes"]))


def test_tp_metrics_reach_tunes_results(study):
    with_tp = [d for d in study["trial_dirs"] if "coeff=0.5" in d.name]
    assert len(with_tp) == 2
    for trial_dir in with_tp:
        rows = read_csv(trial_dir / "progress.csv")
        last = rows[-1]
        for metric in (
            "tp_loss",
            "tp_prediction_mean",
            "tp_target_mean",
            "tp_episode_len_mean",
            "tp_prediction_target_corr",
        ):
            assert last[f"learners/default_policy/{metric}"] != "", metric
        assert 0.0 <= float(last["learners/default_policy/tp_prediction_mean"]) <= 1.0
        assert float(last["learners/default_policy/tp_episode_len_mean"]) > 1.0
        assert rows[-1]["env_steps_per_s"] and float(rows[-1]["env_steps_per_s"]) > 0
        assert list(trial_dir.glob("events.out.tfevents.*")), "TensorBoard event file missing"


def test_summary_compares_tp_with_the_baseline(study):
    # One summary, the analysis' (final return: the last 10% of each trial's episodes), in STUDY/analysis/.
    summary = read_csv(study["study_dir"] / "analysis" / "summary.csv")
    assert [(float(r["tp_coeff"]), int(r["seeds"])) for r in summary] == [(0.0, 2), (0.5, 2)]
    assert summary[0]["verdict"] == "baseline" and summary[1]["final_return_diff"] != ""
    assert "Summary (final return: mean return of each trial's last 10% of episodes;" in study["resumed"].stdout
    assert "too few seeds to conclude anything" in study["resumed"].stdout


def test_code_json_records_the_commit_of_every_run_and_the_loss(study):
    """The first run and both resumes each add their commit; the record says the trials' loss and units."""
    record = read_code_record(study["study_dir"])
    assert [run["resumed"] for run in record["runs"]] == [False, True, True]
    assert {run["commit"] for run in record["runs"]} == {rl_tp_commit()}
    assert record["algorithm"] == STUDY_ALGORITHM
    assert record["loss_reduction"] == f"mean (RLlib's {STUDY_ALGORITHM} loss)"
    assert record["tp_coeff_units"] == TP_COEFF_UNITS


def test_a_new_run_refuses_the_existing_study_folder(study):
    before = sorted(p.name for p in study["study_dir"].iterdir())
    result = run_cli(study["config"], "--storage-path", study["storage"], timeout=120)
    assert result.returncode == 2
    assert "already exists and is never overwritten; allowed: --resume" in result.stderr
    assert sorted(p.name for p in study["study_dir"].iterdir()) == before
