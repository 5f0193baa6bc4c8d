"""A two-node local Ray cluster: `--address` joins it and trials run on both nodes."""

import csv

import pytest
from ray.cluster_utils import Cluster

from tests.study_files import run_cli, small_batches, tiny_study, trial_dirs

STUDY = tiny_study("two_nodes", coeff=0.5, rllib=small_batches(128, 64))


@pytest.fixture(scope="module")
def cluster():
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    yield cluster
    cluster.shutdown()


def cli(*argv, timeout=300):
    return run_cli(*argv, timeout=timeout)


def test_trials_are_spread_over_both_nodes(cluster, tmp_path):
    config = tmp_path / "two_nodes.yaml"
    config.write_text(STUDY)
    run = cli(config, "--address", cluster.address, "--storage-path", tmp_path / "shared")
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    trials = trial_dirs(tmp_path / "shared" / "two_nodes")
    assert len(trials) == 2
    nodes = set()
    for trial_dir in trials:
        with (trial_dir / "progress.csv").open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        assert int(rows[-1]["training_iteration"]) == 2
        nodes |= {row["ray_node_id"] for row in rows}
        assert (trial_dir / "episodes.csv").exists()
    assert nodes == {node.node_id for node in cluster.list_all_nodes()}


def test_trial_larger_than_the_cluster_is_refused(cluster, tmp_path):
    config = tmp_path / "two_nodes.yaml"
    config.write_text(STUDY)
    run = cli(
        config,
        "--address",
        cluster.address,
        "--storage-path",
        tmp_path / "shared",
        "--set",
        "resources.cpus_per_trial=3",
    )
    assert run.returncode == 2
    assert run.stderr.strip().splitlines() == [
        f"error: {config}: resources.cpus_per_trial (from --set): 3 CPUs per trial, "
        f"but the cluster at {cluster.address} has 2; "
        "allowed: at most 2 (shrink with --set resources.cpus_per_trial=... resources.env_runners=...)"
    ]
    assert not (tmp_path / "shared").exists()
