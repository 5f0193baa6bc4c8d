"""A study file and its `--set` overrides -> a validated `Study`: the one way in for the runner and the tests.

The three steps always run in this order, so a `--set` value is checked like
a value written in the file, and an error names the file, the key and its line
(or the `--set` that made it). Nothing here starts Ray.
"""

from __future__ import annotations

from pathlib import Path

from rl_tp.study.overrides import apply_overrides
from rl_tp.study.schema import Study, parse_study
from rl_tp.study.source import read_study_yaml


def load_study_file(path: str, overrides: list[str], name: str | None = None) -> Study:
    """Read, override and validate a study file (raises StudyError)."""
    data, lines = read_study_yaml(Path(path))
    data, overridden = apply_overrides(data, overrides, path)
    if name is not None:
        data["name"] = name
        overridden.append("name")
    return parse_study(data, lines, path, overridden)
