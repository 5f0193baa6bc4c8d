"""A trial raises (its environment fails on a chosen step): Tune retries it from its last checkpoint.

Real study runner, real Tune: the retry budget comes from the YAML's
`failures.max_failures`, and the retried trial continues its iteration and
env-step counts from the checkpoint instead of starting again from zero.
"""

from tests.reliability.conftest import run_runner
from tests.reliability.envs import FAILING_MODULE_ID
from tests.study_files import check_no_gaps_no_duplicates, small_batches, tiny_study

BATCH = 256
FAIL_AT = 900  # Env step 900 falls in iteration 4 (steps 769..1024).
ENV_STEPS = 1500  # 6 iterations.


def study(marker, max_failures):
    return tiny_study(
        "failing",
        env_id=FAILING_MODULE_ID,
        env_config={"fail_at_step": FAIL_AT, "marker": str(marker)},
        coeff=0.5,
        seeds=[0],
        stop={"env_steps": ENV_STEPS},
        checkpoint={
            "frequency": 2,
            "keep": 2,
        },  # The failure in iteration 4 rolls back to iteration 2: iteration 3 is replayed.
        failures={"max_failures": max_failures},
        rllib=small_batches(BATCH, 128),
    )


def test_failing_trial_is_retried_from_its_checkpoint(tmp_path):
    marker = tmp_path / "failed_once"
    config = tmp_path / "failing.yaml"
    config.write_text(study(marker, max_failures=1))
    run = run_runner(config, "--storage-path", tmp_path / "results")
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-4000:]
    assert marker.exists(), "the environment never raised: no fault was injected"
    (trial_dir,) = [p.parent for p in (tmp_path / "results" / "failing").glob("*/params.json")]
    assert f"injected failure at step {FAIL_AT}" in (trial_dir / "error.txt").read_text()
    progress = check_no_gaps_no_duplicates(trial_dir, last_iteration=6)
    # Steps continue from the checkpoint: iteration i has sampled exactly i batches in all.
    for row in progress:
        assert float(row["env_runners/num_env_steps_sampled_lifetime"]) == BATCH * int(row["training_iteration"])
    # The rows after the failure come from a trial restored from checkpoint 2, not a fresh one
    # started at 1; the replayed iteration 3 is in progress.csv and episodes.csv once.
    restored_at = [int(r["training_iteration"]) for r in progress if r.get("iterations_since_restore") == "1"]
    assert restored_at[-1] == 3, [(r["training_iteration"], r.get("iterations_since_restore")) for r in progress]


def test_the_retry_budget_comes_from_the_study_file(tmp_path):
    # The YAML's failures.max_failures is what Tune gets (the test above ran with 1, not the default 3).
    from rl_tp.cli.runner import _run_config
    from rl_tp.study.load import load_study_file

    config = tmp_path / "failing.yaml"
    for max_failures in (0, 1, -1):
        config.write_text(study(tmp_path / "marker", max_failures=max_failures))
        run_config = _run_config(load_study_file(str(config), []), str(tmp_path / "results"), [])
        assert run_config.failure_config.max_failures == max_failures
