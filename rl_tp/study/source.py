"""Reading a study file: YAML text -> plain data plus the line of every key.

PyYAML's safe loader follows YAML 1.1, which reads `1e6` as a string; users
write step budgets that way, so the loader here also resolves exponent
notation without a dot as a float. Line numbers are collected from the
composed node tree so error messages can point at the offending key.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from rl_tp.study.errors import StudyError

KeyLines = dict[str, int]


class StudyLoader(yaml.SafeLoader):
    """Safe YAML loader that also reads `1e6`, `-2.5E-3` as floats."""


StudyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def parse_scalar(text: str) -> Any:
    """Parse one `--set` value the way the same text would read in the file."""
    try:
        return yaml.load(text, Loader=StudyLoader)
    except yaml.YAMLError:
        return text


def _collect_lines(node: yaml.Node, prefix: str, lines: KeyLines) -> None:
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            key = f"{prefix}.{key_node.value}" if prefix else str(key_node.value)
            lines.setdefault(key, key_node.start_mark.line + 1)
            _collect_lines(value_node, key, lines)
    elif isinstance(node, yaml.SequenceNode):
        for index, item in enumerate(node.value):
            key = f"{prefix}[{index}]"
            lines.setdefault(key, item.start_mark.line + 1)
            _collect_lines(item, key, lines)


def read_study_yaml(path: Path) -> tuple[dict[str, Any], KeyLines]:
    """Return the file's top-level mapping and `{dotted.key: line}`.

    Raises StudyError for a missing or unreadable file, text that is not
    YAML, and YAML whose top level is not a mapping.
    """
    file = str(path)
    if not path.is_file():
        raise StudyError(file, None, "no such file", "a path to an existing .yaml study file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise StudyError(file, None, f"cannot read the file ({error})", "a readable UTF-8 YAML file") from None
    try:
        node = yaml.compose(text, Loader=StudyLoader)
        data = yaml.load(text, Loader=StudyLoader)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(error, "problem", None) or "invalid syntax"
        raise StudyError(file, None, f"not valid YAML{where}: {problem}", "a YAML mapping of study keys") from None
    if not isinstance(data, dict):
        kind = "empty" if data is None else type(data).__name__
        raise StudyError(file, None, f"the top level is {kind}, not a mapping", "a YAML mapping of study keys")
    lines: KeyLines = {}
    _collect_lines(node, "", lines)
    return data, lines
