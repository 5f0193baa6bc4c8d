"""A two-node local Ray cluster: `--address` joins it, trials run on both nodes, and one node is removed mid-study.

One cluster (two nodes of one CPU each) serves the module. First a study whose
trial needs more CPUs than the cluster has is refused before anything starts.
Then a two-trial study runs with `--address`, one trial per node; once the
trial on the second node is part-way and checkpointed, that node is removed.
The trial is rescheduled on the head node and resumes from its checkpoint in
the shared storage path: its `progress.csv` shows both nodes, continues the
iteration and env-step counts, and has no gaps or duplicate rows.
"""

import pytest
from ray.cluster_utils import Cluster

from tests.study_files import (
    CliProcess,
    check_no_gaps_no_duplicates,
    read_csv,
    run_cli,
    small_batches,
    study_in_tmp,
    tiny_study,
    trial_dirs,
)
from tests.waiting import wait_until

BATCH = 256
ITERATIONS = 6

STUDY = tiny_study(
    "node_loss",
    coeff=0.5,
    stop={"env_steps": BATCH * ITERATIONS},
    checkpoint={"frequency": 1, "keep": 2},
    failures={"max_failures": 2},
    rllib=small_batches(BATCH, 128),
)


def rows_on(trial_dir, node_id):
    path = trial_dir / "progress.csv"
    return [r for r in read_csv(path) if r.get("ray_node_id") == node_id] if path.exists() else []


@pytest.fixture(scope="module")
def cluster_run(tmp_path_factory):
    config, storage, study_dir = study_in_tmp(tmp_path_factory, STUDY, "node_loss", storage="shared")
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    worker = cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    facts = {
        "config": config,
        "address": cluster.address,
        "study_dir": study_dir,
        "head": cluster.head_node.node_id,
        "worker": worker.node_id,
    }

    def part_way_on_the_worker():
        # Remove the node once its trial has a checkpoint and is part-way through.
        candidates = study_dir.glob("*/") if study_dir.exists() else []
        return next(
            (d for d in candidates if len(rows_on(d, worker.node_id)) >= 2 and list(d.glob("checkpoint_*"))), None
        )

    try:
        facts["refused"] = run_cli(
            config, "--address", cluster.address, "--storage-path", storage, "--set", "resources.cpus_per_trial=3"
        )
        facts["storage_after_refusal"] = storage.exists()
        with CliProcess(config, "--address", cluster.address, "--storage-path", storage) as runner:
            # Not required: the test below says so when no trial ran on the second node.
            victim = wait_until(
                part_way_on_the_worker,
                200,
                "a checkpointed trial part-way on the second node",
                process=runner.process,
                required=False,
            )
            facts["victim"] = victim
            if victim is not None:
                facts["iterations_before_removal"] = len(read_csv(victim / "progress.csv"))
                cluster.remove_node(worker)
            facts["status"] = runner.wait(timeout=240)
        facts["output"] = runner.output()
    finally:
        cluster.shutdown()
    return facts


def test_trial_larger_than_the_cluster_is_refused(cluster_run):
    refused = cluster_run["refused"]
    assert refused.returncode == 2
    assert refused.stderr.strip().splitlines() == [
        f"error: {cluster_run['config']}: resources.cpus_per_trial (from --set): 3 CPUs per trial, "
        f"but the cluster at {cluster_run['address']} has 2; "
        "allowed: at most 2 (shrink with --set resources.cpus_per_trial=... resources.env_runners=...)"
    ]
    assert not cluster_run["storage_after_refusal"]


def test_trials_run_on_both_nodes_and_a_removed_nodes_trial_resumes_on_the_other(cluster_run):
    facts = cluster_run
    assert facts["victim"] is not None, "no trial ran on the second node: " + facts["output"][-3000:]
    assert facts["status"] == 0, facts["output"][-4000:]
    trials = trial_dirs(facts["study_dir"])
    assert len(trials) == 2
    nodes = set()
    for trial_dir in trials:
        progress = check_no_gaps_no_duplicates(trial_dir, last_iteration=ITERATIONS)
        assert progress[-1]["done"] == "True"
        for row in progress:
            assert float(row["env_runners/num_env_steps_sampled_lifetime"]) == BATCH * int(row["training_iteration"])
        nodes |= {row["ray_node_id"] for row in progress}
    assert nodes == {facts["head"], facts["worker"]}
    moved = read_csv(facts["victim"] / "progress.csv")
    on = [r["ray_node_id"] for r in moved]
    # The moved trial ran iterations 1..k on the removed node, then k+1..end on the head node:
    # it resumed from a checkpoint (k >= 1) instead of starting again at iteration 1.
    k = on.count(facts["worker"])
    assert k >= 1 and on == [facts["worker"]] * k + [facts["head"]] * (ITERATIONS - k), on
    assert "error.txt" in {p.name for p in facts["victim"].iterdir()}, "the node loss did not fail the trial"
