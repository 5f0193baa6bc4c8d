"""A node of a two-node local Ray cluster is removed mid-study.

The trial that ran on the removed node is rescheduled on the other one and
resumes from its checkpoint in the shared storage path: its `progress.csv`
shows both nodes, continues the iteration and env-step counts, and has no
gaps or duplicate rows.
"""

import subprocess
import textwrap
import threading
import time

import pytest
from ray.cluster_utils import Cluster

from tests.reliability.conftest import REPO, check_no_gaps_no_duplicates, runner_command, runner_env
from tests.study_files import read_csv

BATCH = 256
ITERATIONS = 6

STUDY = textwrap.dedent(
    f"""\
    name: node_loss
    algorithm: PPO
    env:
      id: CartPole-v1
    tp:
      coeff: 0.5
    seeds: [0, 1]
    stop:
      env_steps: {BATCH * ITERATIONS}
    resources:
      env_runners: 0
      cpus_per_trial: 1
    checkpoint:
      frequency: 1
      keep: 2
    failures:
      max_failures: 2
    rllib:
      training: {{train_batch_size_per_learner: {BATCH}, minibatch_size: 128, num_epochs: 1}}
    """
)


def rows_on(trial_dir, node_id):
    path = trial_dir / "progress.csv"
    return [r for r in read_csv(path) if r.get("ray_node_id") == node_id] if path.exists() else []


@pytest.fixture(scope="module")
def node_loss(tmp_path_factory):
    root = tmp_path_factory.mktemp("node_loss")
    config = root / "node_loss.yaml"
    config.write_text(STUDY)
    storage = root / "shared"
    study_dir = storage / "node_loss"
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    worker = cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    facts = {"study_dir": study_dir, "head": cluster.head_node.node_id, "worker": worker.node_id}
    process = subprocess.Popen(
        runner_command(config, "--address", cluster.address, "--storage-path", storage), cwd=REPO, env=runner_env(),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    output = []
    reader = threading.Thread(target=lambda: output.extend(process.stdout), daemon=True)
    reader.start()
    try:
        deadline = time.time() + 200
        victim = None
        while time.time() < deadline and process.poll() is None and victim is None:
            for trial_dir in study_dir.glob("*/") if study_dir.exists() else []:
                # Remove the node once its trial has a checkpoint and is part-way through.
                if len(rows_on(trial_dir, worker.node_id)) >= 2 and list(trial_dir.glob("checkpoint_*")):
                    victim = trial_dir
            time.sleep(0.2)
        facts["victim"] = victim
        if victim is not None:
            facts["iterations_before_removal"] = len(read_csv(victim / "progress.csv"))
            cluster.remove_node(worker)
        facts["status"] = process.wait(timeout=240)
    finally:
        if process.poll() is None:
            process.kill()
        reader.join(timeout=10)
        cluster.shutdown()
    facts["output"] = "".join(output)
    return facts


def test_trials_of_a_removed_node_resume_on_the_other_node(node_loss):
    facts = node_loss
    assert facts["victim"] is not None, "no trial ran on the second node: " + facts["output"][-3000:]
    assert facts["status"] == 0, facts["output"][-4000:]
    trial_dirs = sorted(p for p in facts["study_dir"].iterdir() if p.is_dir())
    assert len(trial_dirs) == 2
    for trial_dir in trial_dirs:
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
