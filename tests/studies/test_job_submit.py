"""`ray job submit` of a tiny study to a Ray head started by the test, as docs/cluster.md describes;
and the cluster-launcher example passes Ray's own config validation."""

import json
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import pytest
import yaml

from tests.study_files import read_csv
from tests.timescale import scaled

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
STUDY = textwrap.dedent(
    """\
    name: submitted
    algorithm: PPO
    env:
      id: CartPole-v1
    tp:
      coeff: 0.5
    seeds: [0]
    stop:
      iterations: 2
    resources:
      env_runners: 0
      cpus_per_trial: 1
    rllib:
      training:
        train_batch_size_per_learner: 128
        minibatch_size: 64
        num_epochs: 1
    """
)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def ray_cli(*args, timeout=120) -> subprocess.CompletedProcess:
    """`ray ARGS...`; `timeout` in idle-machine seconds, scaled (`tests/timescale.py`)."""
    return subprocess.run([str(BIN / "ray"), *map(str, args)], capture_output=True, text=True, timeout=scaled(timeout))


@pytest.fixture(scope="module")
def head():
    """`ray start --head --block` on 127.0.0.1 (its own temp dir); SIGTERM stops exactly the processes it started."""
    temp_dir = tempfile.mkdtemp(prefix="rtjob", dir="/tmp")  # Short: Ray's socket paths must fit 107 bytes.
    port, dashboard, agent = free_port(), free_port(), free_port()
    process = subprocess.Popen(
        [
            str(BIN / "ray"),
            "start",
            "--head",
            "--block",
            f"--port={port}",
            "--node-ip-address=127.0.0.1",
            "--dashboard-host=127.0.0.1",
            f"--dashboard-port={dashboard}",
            "--num-cpus=2",
            f"--temp-dir={temp_dir}",
            "--disable-usage-stats",
            "--include-dashboard=true",
            f"--dashboard-agent-listen-port={agent}",
        ],  # Not the default 52365: another Ray on this machine may hold it.
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    address = f"http://127.0.0.1:{dashboard}"
    try:
        deadline = time.time() + scaled(120)
        while time.time() < deadline:
            if ray_cli("job", "list", "--address", address, timeout=60).returncode == 0:
                break
            assert process.poll() is None, "ray start --head exited"
            time.sleep(2)
        else:
            pytest.fail(f"the Ray head's job API did not come up in {scaled(120):.0f} s")
        yield address
    finally:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(timeout=scaled(60))
        except subprocess.TimeoutExpired:
            process.kill()
        shutil.rmtree(temp_dir, ignore_errors=True)


def test_a_study_submitted_as_a_ray_job_runs_on_the_cluster(head, tmp_path):
    config = tmp_path / "submitted.yaml"
    config.write_text(STUDY)
    storage = tmp_path / "shared"
    runtime_env = {"working_dir": str(REPO), "excludes": ["results/", ".venv/", "**/__pycache__/"]}
    deadline = time.time() + scaled(120)
    while True:  # The head's job agent starts a little after its HTTP API: "No available agent", try again.
        submitted = ray_cli(
            "job",
            "submit",
            "--address",
            head,
            "--no-wait",
            "--submission-id",
            "rl_tp_tiny",
            "--runtime-env-json",
            json.dumps(runtime_env),
            "--",
            BIN / "rl-tp",
            "tune",
            config,
            "--storage-path",
            storage,
        )
        if submitted.returncode == 0 or "No available agent" not in submitted.stderr or time.time() > deadline:
            break
        time.sleep(3)
    assert submitted.returncode == 0, submitted.stdout[-2000:] + submitted.stderr[-2000:]
    deadline, status = time.time() + scaled(420), ""
    while time.time() < deadline:
        status = ray_cli("job", "status", "rl_tp_tiny", "--address", head).stdout.lower()
        if any(state in status for state in ("succeeded", "failed", "stopped")):
            break
        time.sleep(3)
    logs = ray_cli("job", "logs", "rl_tp_tiny", "--address", head).stdout
    assert "succeeded" in status, status[-1000:] + logs[-3000:]
    assert "joined the Ray cluster at" in logs and f"results: {storage / 'submitted'}" in logs
    trials = [p for p in (storage / "submitted").iterdir() if p.is_dir() and p.name.startswith("PPO_")]
    assert len(trials) == 1 and int(read_csv(trials[0] / "progress.csv")[-1]["training_iteration"]) == 2


def test_the_cluster_launcher_example_is_a_valid_ray_cluster_config():
    from ray.autoscaler._private.util import prepare_config, validate_config

    config = yaml.safe_load((REPO / "cluster" / "example.yaml").read_text())
    validate_config(prepare_config(config))
    assert config["file_mounts"] == {"~/rl-tp": "."}
    assert any("pip install" in c and "~/rl-tp" in c for c in config["setup_commands"])
