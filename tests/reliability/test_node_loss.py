"""A node of a two-node local Ray cluster is removed mid-study.

The trial that ran on the removed node is rescheduled on the other one and
resumes from its checkpoint in the shared storage path: its `progress.csv`
shows both nodes, continues the iteration and env-step counts, and has no
gaps or duplicate rows.
"""

import pytest
from ray.cluster_utils import Cluster

from tests.reliability.conftest import check_no_gaps_no_duplicates, start_runner
from tests.study_files import read_csv, small_batches, study_in_tmp, tiny_study, trial_dirs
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
def node_loss(tmp_path_factory):
    config, storage, study_dir = study_in_tmp(tmp_path_factory, STUDY, "node_loss", storage="shared")
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    worker = cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    facts = {"study_dir": study_dir, "head": cluster.head_node.node_id, "worker": worker.node_id}

    def part_way_on_the_worker():
        # Remove the node once its trial has a checkpoint and is part-way through.
        candidates = study_dir.glob("*/") if study_dir.exists() else []
        return next(
            (d for d in candidates if len(rows_on(d, worker.node_id)) >= 2 and list(d.glob("checkpoint_*"))), None
        )

    try:
        with start_runner(config, "--address", cluster.address, "--storage-path", storage) as runner:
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


def test_trials_of_a_removed_node_resume_on_the_other_node(node_loss):
    facts = node_loss
    assert facts["victim"] is not None, "no trial ran on the second node: " + facts["output"][-3000:]
    assert facts["status"] == 0, facts["output"][-4000:]
    trials = trial_dirs(facts["study_dir"])
    assert len(trials) == 2
    for trial_dir in trials:
        progress = check_no_gaps_no_duplicates(trial_dir, last_iteration=ITERATIONS)
        assert progress[-1]["done"] == "True"
        for row in progress:
            assert float(row["env_runners/num_env_steps_sampled_lifetime"]) == BATCH * int(row["training_iteration"])
    moved = read_csv(facts["victim"] / "progress.csv")
    nodes = [r["ray_node_id"] for r in moved]
    # The moved trial ran iterations 1..k on the removed node, then k+1..end on the head node:
    # it resumed from a checkpoint (k >= 1) instead of starting again at iteration 1.
    k = nodes.count(facts["worker"])
    assert k >= 1 and nodes == [facts["worker"]] * k + [facts["head"]] * (ITERATIONS - k), nodes
    assert "error.txt" in {p.name for p in facts["victim"].iterdir()}, "the node loss did not fail the trial"
