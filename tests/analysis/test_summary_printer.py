"""The runner's end-of-run summary is bound before the study runs: an edit of the checkout meanwhile cannot break it.

The edit is simulated: once the printer is bound, every `rl_tp.analysis` module is
forgotten and made unimportable, as a module whose name moved would be. A
summary that imported its modules at the end (the old runner) fails here with
ImportError; the bound one prints the table.
"""

import sys
from importlib.abc import MetaPathFinder

import pytest

from rl_tp.analysis.summary import CONSOLE_HEADER, SUMMARY_CSV
from rl_tp.cli.runner import summary_printer


def is_analysis_module(name: str) -> bool:
    return name == "rl_tp.analysis" or name.startswith("rl_tp.analysis.")


class RefuseAnalysisImports(MetaPathFinder):
    """A finder that makes `rl_tp.analysis` and its modules unimportable."""

    def find_spec(self, fullname, path=None, target=None):
        if is_analysis_module(fullname):
            raise ImportError(f"{fullname} was edited away while the study ran")
        return None


def test_the_summary_prints_though_the_analysis_modules_became_unimportable(make_study, monkeypatch, capsys):
    study_dir = make_study({(0.0, 1): range(20), (0.5, 1): range(5, 25)}, done=True)
    print_summary = summary_printer()

    for name in [name for name in sys.modules if is_analysis_module(name)]:
        monkeypatch.delitem(sys.modules, name)  # restored when the test ends
    monkeypatch.setattr(sys, "meta_path", [RefuseAnalysisImports(), *sys.meta_path])
    with pytest.raises(ImportError, match="edited away"):
        __import__("rl_tp.analysis.summary")

    print_summary(str(study_dir))
    out = capsys.readouterr().out
    assert CONSOLE_HEADER in out
    assert f"summary: {study_dir / 'analysis' / SUMMARY_CSV}" in out
    assert (study_dir / "analysis" / SUMMARY_CSV).is_file()
