"""On a study from a real tiny run of `python -m rl_tp.tune`: load_results, the notebook, a study checkpoint, the
calibration over its TP seeds and the `report:` keys its params.json records."""

import base64
import csv
import json
import math
from pathlib import Path

import nbformat
from nbclient import NotebookClient

from rl_tp import evaluate
from rl_tp.analysis import load_results
from rl_tp.analysis.calibration import calibrate
from rl_tp.analysis.report import study_calibration
from rl_tp.analysis.rollout import play, restore
from tests.analysis.conftest import write_trial
from tests.timescale import scaled

REPO = Path(__file__).resolve().parents[2]
NOTEBOOK = REPO / "notebooks" / "analysis.ipynb"


def test_load_results_reads_every_trial_of_the_real_run(tiny_study):
    study = load_results(tiny_study)
    assert study.problems == []
    assert sorted(zip(study.trials["tp_coeff"], study.trials["seed"], strict=True)) == [
        (0.0, 0),
        (0.0, 1),
        (0.5, 0),
        (0.5, 1),
    ]
    assert set(study.trials["setting"]) == {"A3C CartPole-v1"} and study.trials["checkpoint"].notna().all()
    assert study.trials["finished"].tolist() == [True] * 4  # Tune's `done` on each last result
    iterations = set(study.iterations["training_iteration"])
    assert iterations == set(range(1, max(iterations) + 1)) and max(iterations) >= 2
    assert {"tp_loss", "tp_prediction_target_corr", "tp_prediction_mean"} <= set(study.iterations.columns)
    for trial, episodes in study.episodes.groupby("trial"):
        with (tiny_study / trial / "episodes.csv").open(newline="") as handle:
            on_disk = list(csv.DictReader(handle))
        assert episodes["episode_return"].tolist() == [float(r["episode_return"]) for r in on_disk]
        assert episodes["episode"].tolist() == list(range(1, len(on_disk) + 1))
        assert episodes["env_steps"].is_monotonic_increasing and episodes["training_iteration"].is_monotonic_increasing
        assert (episodes["episode_return"] == episodes["episode_length"]).all()  # CartPole


def execute_notebook(monkeypatch, study: Path, out: Path, window: int, calibration_episodes: int):
    """The committed notebook, run top to bottom on `study` the way a user points it there (its environment
    variables), with its outputs."""
    monkeypatch.setenv("RL_TP_STUDY", str(study))
    monkeypatch.setenv("RL_TP_ANALYSIS_OUT", str(out))
    monkeypatch.setenv("RL_TP_WINDOW", str(window))
    monkeypatch.setenv("RL_TP_CALIBRATION_EPISODES", str(calibration_episodes))
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    assert all(not cell.get("outputs") for cell in notebook.cells if cell.cell_type == "code")  # committed clean
    NotebookClient(
        notebook,
        timeout=math.ceil(scaled(240)),
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOK.parent)}},
    ).execute()
    return notebook


def test_the_notebook_executes_top_to_bottom(tiny_study, tmp_path, monkeypatch):
    out = tmp_path / "analysis"
    notebook = execute_notebook(monkeypatch, tiny_study, out, window=10, calibration_episodes=2)
    images = [
        o
        for cell in notebook.cells
        if cell.cell_type == "code"
        for o in cell.outputs
        if "image/png" in o.get("data", {})
    ]
    assert len(images) == 2  # learning curves and TP diagnostics (no sweep, one environment)
    assert base64.b64decode(images[0]["data"]["image/png"]) == (out / "learning_curves.png").read_bytes()
    markdown = [
        o["data"]["text/markdown"]
        for cell in notebook.cells
        if cell.cell_type == "code"
        for o in cell.outputs
        if "text/markdown" in o.get("data", {})
    ]
    assert "too few seeds to conclude anything" in markdown[0].lower()


def test_the_notebook_shows_a_running_study_and_scores_only_its_finished_trials(tmp_path, monkeypatch):
    study_dir = tmp_path / "running"
    write_trial(study_dir, 0, [1.0] * 20, coeff=0.0, seed=0, done=False)
    write_trial(study_dir, 1, [2.0] * 20, coeff=0.5, seed=0, done=False)
    notebook = execute_notebook(monkeypatch, study_dir, tmp_path / "analysis", window=5, calibration_episodes=0)
    printed = "".join(o.get("text", "") for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs)
    assert printed.count("not scored yet:") == 2 and "not finished (at 400 env steps)" in printed
    assert "no finished trial yet: no summary" in printed
    assert (tmp_path / "analysis" / "learning_curves.png").exists()  # the curves show both trials so far


def test_evaluate_restores_a_study_checkpoint(tiny_study, capsys):
    checkpoint = load_results(tiny_study).trials.query("tp_coeff > 0")["checkpoint"].iloc[0]
    assert evaluate.main([str(checkpoint), "--episodes", "1"]) == 0
    assert "A3C on CartPole-v1 (greedy), TP head: yes" in capsys.readouterr().out


def test_the_runner_records_the_study_files_report_section_in_every_params_json(tiny_study):
    params = [json.loads(path.read_text()) for path in sorted(tiny_study.glob("*/params.json"))]
    assert len(params) == 4  # The quickstart study sets no report key: every one is recorded unset.
    assert [p["report"] for p in params] == [{"threshold": None, "win_rate_target": None, "window": None}] * 4


def test_the_calibration_pools_the_final_checkpoints_of_both_tp_seeds(tiny_study):
    study = load_results(tiny_study)
    ((setting, by_coeff),) = study_calibration(study, episodes=2).items()
    assert setting == "A3C CartPole-v1" and list(by_coeff) == [0.5]
    pooled = by_coeff[0.5]
    assert pooled.seeds == 2 and pooled.episodes == 4
    # The pool is exactly the two seeds' own roll-outs (greedy, seeded alike), bin by bin.
    checkpoints = study.trials.query("tp_coeff == 0.5").sort_values("seed")["checkpoint"]
    alone = [calibrate(play(restore(path), 2, explore=False, seed=0)) for path in checkpoints]
    assert pooled.counts.tolist() == (alone[0].counts + alone[1].counts).tolist()
