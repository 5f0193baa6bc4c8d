"""`benchmarks/policy_drift.py --quick` on a real study checkpoint (the suite's tiny CartPole quickstart study).

CartPole pays 1 per step, so every phase's mean return must equal its mean episode length: the
script sums an episode's rewards over all its chunks, not only the last one.
"""

import importlib
import pickle
import subprocess
import sys

import pandas as pd
import pytest
from ray.rllib.env.single_agent_episode import SingleAgentEpisode

from tests.benchmark_runs import BENCHMARKS, run_quick
from tests.timescale import scaled

sys.path.insert(0, str(BENCHMARKS))  # The script imports benchlib as its neighbour, as a script does.
policy_drift = importlib.import_module("policy_drift")


@pytest.fixture
def tp_checkpoint(quickstart_study):
    run, study_dir = quickstart_study
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    trial = sorted(study_dir.glob("*coeff=0.5000"))[0]
    return sorted(trial.glob("checkpoint_*"))[-1]


def test_quick_drift_plays_the_checkpoint_frozen_then_training_then_frozen(tp_checkpoint):
    out, records = run_quick("policy_drift.py", str(tp_checkpoint), "--above", "20", timeout=300)
    (record,) = records
    assert record["benchmark"] == "policy_drift"
    config, figures = record["config"], record["figures"]
    with (tp_checkpoint / "algorithm_state.pkl").open("rb") as handle:
        iteration = pickle.load(handle)["training_iteration"]
    recorded = pd.read_csv(tp_checkpoint.parent / "episodes.csv")
    recorded = recorded[recorded.training_iteration <= iteration].tail(100)
    assert config["iteration"] == iteration and config["tp_coeff"] == 0.5
    assert config["workers"] == 1 and config["envs_per_worker"] == 1 and config["env_steps_per_phase"] == 600
    assert config["mean_length_n"] == pytest.approx(recorded.episode_length.mean())
    assert figures["recorded"]["episodes"] == len(recorded)
    assert figures["recorded"]["return_median"] == pytest.approx(recorded.episode_return.median())
    for phase in (
        "frozen",
        "training",
        "frozen_after",
        "frozen_observer",
        "training_observer",
        "frozen_after_observer",
    ):
        f = figures[phase]
        assert f["episodes"] >= 1 and f["return_mean"] == pytest.approx(f["length_mean"]), phase
        assert f["return_q10"] <= f["return_median"] <= f["return_q90"] and 0 <= f["share_above"] <= 1
    # K = 1, t_max 20: 600 env steps are 30 rollouts, each one update, then more until the episode under
    # way at the cut ends; CartPole's episodes are short, so none is left under way.
    for phase in ("frozen", "training", "frozen_after"):
        assert 600 <= figures[phase]["env_steps"] <= 1200 and figures[phase]["episodes_cut"] == 0, phase
    assert figures["training"]["updates"] == figures["training"]["env_steps"] // 20 >= 30
    assert figures["training"]["max_weight_change"] > 0
    assert "training_observer" in out


def refusal(path) -> str:
    """The one line `policy_drift.py --quick PATH` refuses PATH with (it must exit non-zero)."""
    run = subprocess.run(
        [sys.executable, str(BENCHMARKS / "policy_drift.py"), "--quick", str(path)],
        capture_output=True,
        text=True,
        timeout=scaled(120),
    )
    assert run.returncode != 0
    (line,) = run.stderr.strip().splitlines()
    return line


def test_a_folder_that_is_no_study_checkpoint_gets_one_line_naming_the_file(tmp_path):
    checkpoint = tmp_path / "trial" / "checkpoint_000001"
    checkpoint.mkdir(parents=True)
    line = refusal(checkpoint)
    assert line.startswith("policy_drift.py: ") and str(tmp_path / "trial" / "params.json") in line


def test_a_path_that_does_not_exist_gets_one_line_naming_it(tmp_path):
    missing = tmp_path / "no_such_checkpoint"
    assert refusal(missing) == f"policy_drift.py: {missing}: no such folder; pass a study trial's checkpoint_NNNNNN"


def real_episode(rewards: list[float]) -> SingleAgentEpisode:
    """A real RLlib episode of len(rewards) steps, ended (the last chunk an `on_episode_end` receives)."""
    steps = len(rewards)
    return SingleAgentEpisode(
        observations=[0] * (steps + 1),
        actions=[0] * steps,
        rewards=rewards,
        infos=[{}] * (steps + 1),
        terminated=True,
        len_lookback_buffer=0,  # Else RLlib takes all the given steps as lookback, outside the episode.
    )


def test_after_the_cut_each_env_gives_only_the_episode_it_had_under_way():
    sink = policy_drift.EpisodeSink()
    record = sink.callback()
    record(episode=real_episode([1.0, 1.0]), env_index=0)
    record(episode=real_episode([1.0]), env_index=1)
    sink.close(num_envs=2)
    assert sink.waiting == 2
    # Env 1's episode under way at the cut ends first (its two chunks summed); its next one was started
    # after the cut and is left out; then env 0's.
    record(episode=real_episode([2.0, 2.0]), prev_episode_chunks=[real_episode([3.0])], env_index=1)
    record(episode=real_episode([5.0]), env_index=1)
    assert sink.waiting == 1
    record(episode=real_episode([4.0]), env_index=0)
    assert sink.waiting == 0
    assert [episode_return for _, episode_return in sink.episodes] == [2.0, 1.0, 7.0, 4.0]
    sink.open()
    assert sink.episodes == [] and sink.waiting == 0
