"""`--set KEY=VALUE`: change one study key from the command line.

Values are read as YAML (`--set seeds=[0]`, `--set 'tp.coeff={grid_search: [0, 1]}'`,
`--set stop.env_steps=1e6`), so a value means the same on the command line as
in the file. Keys are checked against the schema before anything is applied,
so a typo is refused rather than silently ignored.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable
from typing import Any

from rl_tp.study.errors import StudyError
from rl_tp.study.schema import FREE_FORM_SECTIONS, SECTIONS, SUBSECTIONS
from rl_tp.study.source import parse_scalar
from rl_tp.validation import did_you_mean


def _check_key(file: str, key: str) -> None:
    parts = key.split(".")
    if any(not part for part in parts):
        raise StudyError(file, f"--set {key}", "empty key segment", "dotted keys such as tp.coeff, stop.env_steps")
    if any(key.startswith(free + ".") for free in FREE_FORM_SECTIONS):
        return
    valid = set(SECTIONS) | {f"{top}.{sub}" for top, subs in {**SECTIONS, **SUBSECTIONS}.items() for sub in subs}
    if key in valid:
        return
    top = parts[0]
    if ".".join(parts[:2]) in SUBSECTIONS:
        choices = [f"{parts[0]}.{parts[1]}.{sub}" for sub in SUBSECTIONS[".".join(parts[:2])]]
    elif top in SECTIONS:
        choices = [f"{top}.{sub}" for sub in SECTIONS[top]] or [top]
        choices += [f"{free}.<key>" for free in FREE_FORM_SECTIONS if free.split(".")[0] == top]
    else:
        choices = list(SECTIONS)
    raise StudyError(file, f"--set {key}", f"unknown key{did_you_mean(key, sorted(valid))}", ", ".join(choices))


def apply_overrides(data: dict[str, Any], assignments: Iterable[str], file: str) -> tuple[dict[str, Any], list[str]]:
    """Return a copy of `data` with every `KEY=VALUE` applied, and the keys set."""
    data = copy.deepcopy(data)
    keys: list[str] = []
    for assignment in assignments:
        key, sep, text = assignment.partition("=")
        key = key.strip()
        if not sep or not key:
            raise StudyError(file, f"--set {assignment}", "expected KEY=VALUE", "e.g. --set tp.coeff=0.75")
        _check_key(file, key)
        parts = key.split(".")
        node = data
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                node[part] = {}
            node = node[part]
        node[parts[-1]] = parse_scalar(text)
        keys.append(key)
    return data, keys
