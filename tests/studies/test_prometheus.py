"""A real Prometheus scrapes TP's gauges while a study runs, and answers for them on its HTTP query API.

What a user does to watch TP in Prometheus (docs/studies.md, "TP's metrics live"): start Debian's
`prometheus` on the scrape config Ray writes for the session (`<session>/metrics/prometheus/
prometheus.yml`, whose file-based discovery lists the nodes' metrics endpoints), with Ray's bearer
token added, then query `ray_rl_tp_tp_loss`. The test changes three things in that config, each for
this machine: the targets are read from Ray's discovery file and written back on loopback (again
whenever Ray's changes: the node's metrics port is added after the first targets), the scrape
interval is 2 s instead of 10 s, and the token is the one `ray get-auth-token` prints.
`.ci/run` installs the package; elsewhere, without `prometheus` on PATH, the test is skipped and
says so (in CI it fails instead).
"""

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import urllib.parse
import urllib.request
from pathlib import Path

import pytest
import yaml

from tests.studies.test_study_run import auth_token, get
from tests.study_files import CliProcess, small_batches, study_in_tmp, tiny_study
from tests.timescale import scaled
from tests.waiting import Deadline, wait_until

PROMETHEUS = shutil.which("prometheus")
STUDY = tiny_study(
    "prometheus",
    coeff="0.5",
    seeds="[0]",
    stop={"iterations": 400},  # far more than the test needs: it stops the study itself
    rllib={**small_batches(256, 128), "reporting": {"min_time_s_per_iteration": 0}},
)
SECONDS_TO_ANSWER = 240
"""From the study's start to Prometheus answering with a TP loss (Ray's start, the first results,
Ray's 5 s metrics export, a 2 s scrape), on a loaded machine."""

if PROMETHEUS is None and os.environ.get("CI"):
    pytest.fail("no `prometheus` on PATH in CI: .ci/run installs Debian's prometheus package", pytrace=False)
pytestmark = pytest.mark.skipif(
    PROMETHEUS is None,
    reason="no `prometheus` on PATH (`apt-get install prometheus`, as .ci/run does, runs this test)",
)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def session_dir(dashboard: str) -> Path | None:
    """The Ray session folder of the study's local Ray, as its dashboard's node summary names it."""
    found = re.search(r'"sessionDir": "([^"]+)"', get(f"{dashboard}/nodes?view=summary").decode())
    return Path(found.group(1)) if found else None


def ray_discovery_file(session: Path) -> Path:
    """The discovery file that Ray's scrape config for `session` names (Ray rewrites it as nodes and ports appear)."""
    config = yaml.safe_load((session / "metrics" / "prometheus" / "prometheus.yml").read_text())
    (discovery_file,) = config["scrape_configs"][0]["file_sd_configs"][0]["files"]
    return Path(discovery_file)


def copy_discovery_onto_loopback(ray_file: Path, loopback: Path) -> list[str]:
    """Ray's discovery list with every target on 127.0.0.1, written to `loopback` when it changed; the targets."""
    groups = json.loads(ray_file.read_text()) if ray_file.exists() else []
    targets = sorted({f"127.0.0.1:{target.rsplit(':', 1)[1]}" for group in groups for target in group["targets"]})
    text = json.dumps([{"labels": {"job": "ray"}, "targets": targets}])
    if targets and (not loopback.exists() or loopback.read_text() != text):
        loopback.write_text(text)  # Prometheus re-reads a discovery file when it changes.
    return targets


def loopback_scrape_config(session: Path, folder: Path) -> Path:
    """Ray's scrape config for `session`, discovering from `folder/discovery.json`, every 2 s, with the token."""
    config = yaml.safe_load((session / "metrics" / "prometheus" / "prometheus.yml").read_text())
    job = config["scrape_configs"][0]
    job["file_sd_configs"] = [{"files": [str(folder / "discovery.json")]}]
    config["global"]["scrape_interval"] = "2s"
    if auth_token():
        token = folder / "token"
        token.write_text(auth_token())
        job["authorization"] = {"type": "Bearer", "credentials_file": str(token)}
    path = folder / "prometheus.yml"
    path.write_text(yaml.safe_dump(config))
    return path


def query(port: int, expression: str) -> list:
    """Prometheus' instant query: the result's series (empty until it has scraped one)."""
    url = f"http://127.0.0.1:{port}/api/v1/query?" + urllib.parse.urlencode({"query": expression})
    with urllib.request.urlopen(url, timeout=scaled(10)) as response:
        payload = json.loads(response.read())
    return payload["data"]["result"] if payload.get("status") == "success" else []


@pytest.fixture(scope="module")
def scraped(tmp_path_factory):
    config, storage, _ = study_in_tmp(tmp_path_factory, STUDY, "prometheus")
    folder = tmp_path_factory.mktemp("prometheus_server")
    port = free_port()
    deadline = Deadline(SECONDS_TO_ANSWER)
    with CliProcess(config, "--storage-path", storage) as cli:
        dashboard = wait_until(
            lambda: next((line.split()[-1] for line in list(cli.lines) if line.startswith("Ray dashboard: ")), None),
            deadline,
            "the runner to print the dashboard address",
            process=cli.process,
        )
        session = wait_until(lambda: session_dir(dashboard), deadline, "the session folder", process=cli.process)
        ray_file, loopback = ray_discovery_file(session), folder / "discovery.json"
        wait_until(
            lambda: copy_discovery_onto_loopback(ray_file, loopback),
            deadline,
            "Ray's discovery file",
            process=cli.process,
        )
        scrape_config = loopback_scrape_config(session, folder)
        log = folder / "prometheus.log"
        with log.open("w") as output:
            server = subprocess.Popen(
                [
                    PROMETHEUS,
                    f"--config.file={scrape_config}",
                    f"--storage.tsdb.path={folder / 'data'}",
                    f"--web.listen-address=127.0.0.1:{port}",
                ],
                stdout=output,
                stderr=subprocess.STDOUT,
            )
        try:
            series = wait_until(
                lambda: copy_discovery_onto_loopback(ray_file, loopback) and query(port, "ray_rl_tp_tp_loss"),
                deadline,
                f"Prometheus to answer for ray_rl_tp_tp_loss (its log: {log})",
                interval_s=1,
                process=cli.process,
            )
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/v1/targets", timeout=scaled(10)) as response:
                targets = json.loads(response.read())
        finally:
            server.terminate()
            server.wait(timeout=scaled(30))
        cli.process.send_signal(signal.SIGINT)
        cli.wait(timeout=180)
    return {"series": series, "targets": targets["data"]["activeTargets"], "scrape_config": scrape_config}


def test_prometheus_answers_for_the_tp_loss_of_the_running_trial(scraped):
    (series,) = scraped["series"]  # one trial, one module
    labels = series["metric"]
    assert labels["__name__"] == "ray_rl_tp_tp_loss" and labels["job"] == "ray"
    assert labels["module"] == "default_policy" and labels["trial"].startswith("PPO_CartPole-v1_")
    _, value = series["value"]
    assert 0.0 <= float(value) < 10.0  # an MSE of predictions in [0, 1] against targets in [0, 1]


def test_prometheus_scraped_the_nodes_ray_discovered_with_the_token(scraped):
    assert scraped["targets"] and all(t["scrapeUrl"].startswith("http://127.0.0.1:") for t in scraped["targets"])
    assert any(t["health"] == "up" for t in scraped["targets"]), scraped["targets"]
