"""Figures are written as non-empty PNGs of the expected size; the CLI writes them all, or refuses in one line."""

import csv

import numpy as np
import pytest
from PIL import Image

from rl_tp import analyze
from rl_tp.analysis import figures, load_results
from rl_tp.analysis.aggregate import aggregate_figure, normalised_scores
from rl_tp.analysis.calibration import calibrate, pooled_calibration
from rl_tp.analysis.rollout import EpisodeRollout
from rl_tp.analysis.summary import trial_scores


def rising(level, episodes=40):
    rng = np.random.default_rng(int(level * 100))
    return list(np.linspace(0, level, episodes) + rng.normal(0, 1, episodes))


def png(path):
    assert path.exists() and path.stat().st_size > 5000, path
    image = np.asarray(Image.open(path).convert("RGB"))
    assert image.std() > 10, f"{path} is blank"  # lines and text, not one flat colour
    return image.shape[1], image.shape[0]


def expected_size(columns, rows):
    return round(figures.PANEL_SIZE[0] * columns * figures.DPI), round(figures.PANEL_SIZE[1] * rows * figures.DPI)


@pytest.fixture
def two_envs(make_study):
    make_study({(c, s): rising(10 + 10 * c + s) for c in (0.0, 0.5) for s in range(3)}, env_id="CartPole-v1")
    return make_study({(c, s): rising(20 * (1 + c) + s) for c in (0.0, 0.5) for s in range(3)}, env_id="Acrobot-v1")


def test_learning_curves_have_one_column_per_environment(two_envs, tmp_path):
    study = load_results(two_envs)
    path = figures.save(figures.learning_curves_figure(study, window=5), tmp_path / "curves.png")
    assert png(path) == expected_size(2, 2)


def test_sensitivity_figure_for_a_lambda_sweep(make_study, tmp_path):
    study = load_results(make_study({(c, s): rising(10 * (1 + c)) for c in (0.0, 0.25, 0.5, 1.0) for s in range(2)}))
    assert figures.swept_settings(study) == ["A3C CartPole-v1"]
    path = figures.save(figures.sensitivity_figure(study, 5, trial_scores(study, 5)), tmp_path / "sens.png")
    assert png(path) == expected_size(2, 1)


def test_tp_diagnostics_with_a_calibration_panel(two_envs, tmp_path):
    study = load_results(two_envs)
    rollout = EpisodeRollout(1.0, 50, np.linspace(0, 1, 50), {})
    calibration = {study.settings[0]: {0.5: pooled_calibration([[rollout], [rollout, rollout]])}}
    figure = figures.tp_diagnostics_figure(study, calibration)
    # The first setting's calibration panel says what it pools; the second setting has nothing rolled out.
    legend = [text.get_text() for text in figure.axes[2].get_legend().get_texts()]
    assert legend == ["perfect", "A3C-TP: 2 seeds, 3 episodes"]
    assert [text.get_text() for text in figure.axes[5].texts] == ["no checkpoint rolled out"]
    path = figures.save(figure, tmp_path / "diag.png")
    assert png(path) == expected_size(3, 2)


def test_step_and_episode_axes_read_in_thousands(make_study):
    # 40 episodes per trial, 5 per iteration of 100,000 env steps: the steps axis runs to 800k.
    study = load_results(
        make_study({(c, s): rising(10) for c in (0.0, 0.5) for s in range(2)}, steps_per_iteration=100_000)
    )
    figure = figures.learning_curves_figure(study, window=5)
    figure.canvas.draw()
    steps_axis, episodes_axis = figure.axes[0], figure.axes[1]
    assert steps_axis.get_xlabel() == "env steps" and episodes_axis.get_xlabel() == "episodes"
    labels = [t.get_text() for t in steps_axis.get_xticklabels() if t.get_text()]
    assert labels and all(label.endswith(("k", "M")) or label == "0" for label in labels), labels
    assert "200k" in labels or "500k" in labels or "1M" in labels, labels


def test_calibration_of_a_perfect_head_lies_on_the_diagonal():
    result = calibrate([EpisodeRollout(0.0, n, np.arange(n) / n, {}) for n in (40, 100)], bins=10)
    assert result.counts.sum() == 140 and result.episodes == 2
    np.testing.assert_allclose(result.predicted, result.fraction, atol=0.02)


def test_aggregate_figure_needs_five_environments(make_study, tmp_path):
    for env in ("CartPole-v1", "Acrobot-v1", "MountainCar-v0", "Pendulum-v1", "LunarLander-v3"):
        study_dir = make_study({(c, s): rising(10 + 5 * c + s) for c in (0.0, 0.5) for s in range(3)}, env_id=env)
    scores = trial_scores(load_results(study_dir), 5)
    matrices, environments = normalised_scores(scores)
    assert len(environments) == 5 and {m.shape for m in matrices.values()} == {(3, 5)}
    assert all(0 <= m.min() and m.max() <= 1 for m in matrices.values())
    path = figures.save(aggregate_figure(scores, resamples=200), tmp_path / "agg.png")
    assert png(path) == (1000, 360)
    with pytest.raises(ValueError, match="at least 5 environments"):
        aggregate_figure(scores[scores["environment"] != "Pendulum-v1"], resamples=200)


def test_analyze_writes_figures_and_summary(two_envs, tmp_path, capsys):
    out = tmp_path / "out"
    assert analyze.main([str(two_envs), "--out", str(out), "--window", "5", "--resamples", "500"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "learning_curves.png",
        "summary.csv",
        "summary.md",
        "tp_diagnostics.png",
    ]
    assert png(out / "learning_curves.png") == expected_size(2, 2)
    summary = (out / "summary.md").read_text()
    assert "Too few seeds" not in summary and summary.count("| A3C ") == 4
    assert "no TP trial has a checkpoint yet" in capsys.readouterr().err


def test_analyze_refuses_a_folder_without_a_study_in_one_line(tmp_path, capsys):
    assert analyze.main([str(tmp_path)]) == 2
    captured = capsys.readouterr()
    assert (
        captured.err == f"error: {tmp_path}: holds no study: no trial folder with params.json "
        "(expected a Tune study folder, <storage>/<name>/)\n"
    )
    assert captured.out == ""


def test_analyze_refuses_a_study_without_episodes(make_study, capsys):
    study_dir = make_study({(0.0, 0): [1.0]})
    (next(study_dir.iterdir()) / "episodes.csv").write_text(
        "trial,training_iteration,env_steps,wall_time_s,episode_return,episode_length\n"
    )
    assert analyze.main([str(study_dir)]) == 2
    assert (
        capsys.readouterr().err
        == f"error: {study_dir}: no finished trial has reported an episode yet (nothing to analyse)\n"
    )


def test_analyze_scores_only_finished_trials_and_says_which_it_left_out(make_study, tmp_path, capsys):
    make_study({(0.0, 0): [1.0] * 10, (0.0, 1): [3.0] * 10}, done=True)
    study_dir = make_study({(0.0, 2): [50.0] * 10}, done=False)  # still running: its 50 is not a final return
    out = tmp_path / "out"
    assert analyze.main([str(study_dir), "--out", str(out), "--window", "5", "--resamples", "200"]) == 0
    with (out / "summary.csv").open(newline="") as handle:
        (row,) = list(csv.DictReader(handle))
    assert int(row["seeds"]) == 2 and float(row["final_return_mean"]) == pytest.approx(2.0)
    running = next(p.name for p in study_dir.iterdir() if "seed=2," in p.name)
    note = f"note: {running}: not finished (at 200 env steps); left out until the study is resumed"
    assert note in capsys.readouterr().err.splitlines()
