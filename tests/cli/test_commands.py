"""The `rl-tp` commands on synthetic study folders: atomic analysis output, path resolution, extras."""

import pytest

from rl_tp._extras import MissingExtra, require
from rl_tp.cli import main
from rl_tp.cli.evaluate import resolve_checkpoint


def test_a_failing_analysis_leaves_no_half_written_folder(make_study, monkeypatch, capsys):
    study_dir = make_study({(0.0, s): [1.0 + s] * 20 for s in range(3)} | {(0.5, s): [2.0 + s] * 20 for s in range(3)})
    from rl_tp.analysis import figures
    from rl_tp.analysis.errors import AnalysisError

    def broken(*args, **kwargs):
        raise AnalysisError(study_dir, "the diagnostics figure failed")

    monkeypatch.setattr(figures, "tp_diagnostics_figure", broken)
    assert main(["analyze", str(study_dir), "--resamples", "50"]) == 2
    assert capsys.readouterr().err == f"error: {study_dir}: the diagnostics figure failed\n"
    assert sorted(p.name for p in study_dir.iterdir() if not p.is_dir() or "seed=" not in p.name) == []


def test_analyze_takes_a_relative_path(make_study, monkeypatch, capsys):
    study_dir = make_study({(0.0, 0): [1.0] * 10, (0.5, 0): [2.0] * 10})
    monkeypatch.chdir(study_dir.parent)
    assert main(["analyze", study_dir.name, "--resamples", "50", "--window", "3"]) == 0
    assert (study_dir / "analysis" / "summary.csv").exists() and (
        study_dir / "analysis" / "learning_curves.png"
    ).exists()


def test_evaluate_refuses_a_trial_without_checkpoints(make_study):
    study_dir = make_study({(0.0, 0): [1.0] * 5})
    trial = next(p for p in study_dir.iterdir() if p.is_dir())
    from rl_tp.analysis.errors import AnalysisError

    with pytest.raises(AnalysisError, match="trial folder without a checkpoint"):
        resolve_checkpoint(trial)
    with pytest.raises(AnalysisError, match="trials have no checkpoint yet"):
        resolve_checkpoint(study_dir)


def test_a_missing_extra_is_named_in_one_line(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "rliable" else real(name, *a))
    with pytest.raises(MissingExtra) as error:
        require("analysis")
    assert error.value.one_line() == (
        "error: this needs rl-tp's 'analysis' extra, which is not installed (no module named 'rliable'): "
        "pip install 'rl-tp[analysis]' (in a checkout: .venv/bin/pip install -e '.[analysis]')"
    )
    assert isinstance(error.value, ImportError)


def test_unknown_command_is_one_line(capsys):
    assert main(["nope"]) == 2
    assert (
        capsys.readouterr().err
        == "error: rl-tp: unknown command 'nope'; allowed: tune, analyze, evaluate, probe, bench\n"
    )
