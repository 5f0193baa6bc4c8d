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


def test_a_negative_calibration_count_is_one_line_on_every_command_that_takes_it(make_study, capsys):
    """`rl-tp analyze`, benchmarks/learning.py and study_archive.py share one `--calibration-episodes`: 0 skips
    the calibration, a negative count is refused before any work, in one line, with exit status 2."""
    import subprocess
    import sys
    from pathlib import Path

    study_dir = make_study({(0.0, 0): [1.0] * 10, (0.5, 0): [2.0] * 10})
    with pytest.raises(SystemExit) as exit_:
        main(["analyze", str(study_dir), "--calibration-episodes", "-1"])
    assert exit_.value.code == 2
    assert capsys.readouterr().err == ("error: rl-tp analyze: argument --calibration-episodes: must be >= 0, got -1\n")
    assert not (study_dir / "analysis").exists()
    benchmarks = Path(__file__).resolve().parents[2] / "benchmarks"
    for script in (
        ["learning.py", "--study", "x.yaml", "--analyse-only"],
        ["study_archive.py", "pack", "x.yaml", str(study_dir)],
    ):
        done = subprocess.run(
            [sys.executable, str(benchmarks / script[0]), *script[1:], "--calibration-episodes", "-1"],
            capture_output=True,
            text=True,
            check=False,
        )
        assert done.returncode == 2, done.stderr
        assert done.stderr.splitlines()[-1].endswith("argument --calibration-episodes: must be >= 0, got -1")
