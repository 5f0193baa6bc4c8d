"""The package layout's import rule (issue 15, item 5): each package of rl_tp imports only those below it.

`MAY_IMPORT` is the rule, in one place. Each package's docstring says the same
in its "May import:" paragraph and docs/layout.md shows it as a table; the
tests below check the code and both of those against it, so a change of the
layering is a change of `MAY_IMPORT` first.

Modules are parsed with `ast`, never imported (no Ray, well under a second).
An import counts wherever it is written: at the top, inside a function (the
lazy imports), under `TYPE_CHECKING`; so does a string constant that names an
rl_tp module, which is what `importlib.import_module` is given
(`rl_tp.study.components` looks up the algorithms and network presets that way).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path
from typing import NamedTuple

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "rl_tp"
LAYOUT_DOC = REPO / "docs" / "layout.md"

FOUNDATION = frozenset({"rl_tp._seams", "rl_tp._extras", "rl_tp.validation"})
"""Helpers that import nothing of rl_tp; every other package may import them."""

MAY_IMPORT: dict[str, frozenset[str]] = {
    # The foundation: nothing of rl_tp.
    "rl_tp._seams": frozenset(),
    "rl_tp._extras": frozenset(),
    "rl_tp.validation": frozenset(),
    # The project's own parts, each on its own.
    "rl_tp._quiet": frozenset(),
    "rl_tp.tp": frozenset(),
    "rl_tp.envs": frozenset(),
    "rl_tp.models": frozenset(),
    # The public face: importing it registers the envs and installs the log filters.
    "rl_tp": frozenset({"rl_tp._quiet", "rl_tp.envs", "rl_tp.tp"}),
    "rl_tp.algorithms": frozenset({"rl_tp.tp", "rl_tp.models"}),
    "rl_tp.recording": frozenset({"rl_tp.tp"}),
    # build gives every trial the EpisodeRecorder; components names algorithms and models lazily.
    "rl_tp.study": frozenset({"rl_tp", "rl_tp.tp", "rl_tp.algorithms", "rl_tp.models", "rl_tp.recording"}),
    "rl_tp.analysis": frozenset({"rl_tp", "rl_tp.tp", "rl_tp.envs", "rl_tp.recording"}),
    "rl_tp.cli": frozenset({"rl_tp._quiet", "rl_tp.study", "rl_tp.recording", "rl_tp.analysis"}),
    # `python -m rl_tp.tune` / `.analyze` / `.evaluate`: the commands under their old names.
    "rl_tp.tune": frozenset({"rl_tp.cli"}),
    "rl_tp.analyze": frozenset({"rl_tp.cli"}),
    "rl_tp.evaluate": frozenset({"rl_tp.cli"}),
}
"""Package (or top-level module) -> the other rl_tp packages it may import, besides the foundation."""

HOW_TO_CHANGE = (
    "the rule is MAY_IMPORT in tests/test_layout.py, mirrored in each package's docstring and in docs/layout.md"
)


def allowed(unit: str) -> frozenset[str]:
    return MAY_IMPORT[unit] | ({unit} if unit in FOUNDATION else FOUNDATION | {unit})


def module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def unit_of(name: str) -> str:
    """The package (or top-level module) of rl_tp a module belongs to: `rl_tp.study.build` -> `rl_tp.study`."""
    return ".".join(name.split(".")[:2])


FILES = sorted(PACKAGE.rglob("*.py"))
MODULES = {module_name(path) for path in FILES}


class Import(NamedTuple):
    line: int
    name: str


def _imports(path: Path) -> list[Import]:
    """Every rl_tp module `path` imports (absolute, relative, lazy or named by a string)."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            found += [Import(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # `from . import x` in package a.b is a.b.x; `from ..c import x` is a.c.x
                base = package.split(".")
                source = ".".join(base[: len(base) - node.level + 1] + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            for alias in node.names:
                submodule = f"{source}.{alias.name}"
                found.append(Import(node.lineno, submodule if submodule in MODULES else source))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in MODULES:
            found.append(Import(node.lineno, node.value))
    return [imp for imp in found if imp.name == "rl_tp" or imp.name.startswith("rl_tp.")]


def test_every_module_belongs_to_a_package_of_the_rule():
    units = {unit_of(name) for name in MODULES}
    missing = sorted(units - set(MAY_IMPORT))
    assert not missing, f"packages with no entry in MAY_IMPORT: {missing}; add them ({HOW_TO_CHANGE})"
    stale = sorted(set(MAY_IMPORT) - units)
    assert not stale, f"MAY_IMPORT names packages that do not exist: {stale}"
    unknown = sorted(f"{unit} -> {target}" for unit, targets in MAY_IMPORT.items() for target in targets - units)
    assert not unknown, f"MAY_IMPORT allows packages that do not exist: {unknown}"


def test_the_rule_is_a_layering():
    """No two packages may import each other, even through others: every package sits below the ones using it."""
    placed: set[str] = set()
    remaining = {unit: allowed(unit) - {unit} for unit in MAY_IMPORT}
    while remaining:
        ready = {unit for unit, needs in remaining.items() if needs <= placed}
        assert ready, f"MAY_IMPORT has a cycle among {sorted(remaining)}"
        placed |= ready
        for unit in ready:
            del remaining[unit]


def test_no_package_imports_one_it_may_not():
    broken = []
    for path in FILES:
        name = module_name(path)
        unit = unit_of(name)
        for imp in _imports(path):
            if unit_of(imp.name) not in allowed(unit):
                may = ", ".join(sorted(allowed(unit) - {unit})) or "nothing of rl_tp"
                broken.append(
                    f"{name} ({path.relative_to(REPO)}:{imp.line}) imports {imp.name}; {unit} may import only {may}"
                )
    assert not broken, "forbidden imports:\n" + "\n".join(broken) + f"\n({HOW_TO_CHANGE})"


MAY_IMPORT_PARAGRAPH = re.compile(r"May import:(.*?)(?:\n\s*\n|\Z)", re.S)
NAMED = re.compile(r"`(rl_tp(?:\.\w+)*)`")


def _stated(text: str) -> frozenset[str] | None:
    """The packages a "May import:" paragraph names (the foundation left out), or None without one."""
    match = MAY_IMPORT_PARAGRAPH.search(text)
    if match is None:
        return None
    return frozenset(unit_of(name) for name in NAMED.findall(match.group(1))) - FOUNDATION


# Every package's __init__ and every top-level module (each is a unit of the rule).
RULE_FILES = [path for path in FILES if path.name == "__init__.py" or path.parent == PACKAGE]


@pytest.mark.parametrize("path", RULE_FILES, ids=lambda path: str(path.relative_to(REPO)))
def test_the_docstring_states_the_rule(path):
    docstring = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    unit = unit_of(module_name(path))
    stated = _stated(docstring)
    assert stated is not None, f"{path.relative_to(REPO)}: the docstring has no 'May import:' paragraph"
    stated -= {unit}  # a subpackage's docstring may say "as `rl_tp.envs`"
    expected = MAY_IMPORT[unit] - FOUNDATION
    assert stated == expected, (
        f"{path.relative_to(REPO)}: the docstring's 'May import:' names {sorted(stated)}, "
        f"MAY_IMPORT has {sorted(expected)} ({HOW_TO_CHANGE})"
    )


def test_docs_layout_shows_the_rule():
    """docs/layout.md: one table row per package, `| `PACKAGE` | what lives there | may import |`."""
    rows = {}
    for line in LAYOUT_DOC.read_text(encoding="utf-8").splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if line.startswith("|") and len(cells) == 3 and NAMED.fullmatch(cells[0]):
            rows[NAMED.fullmatch(cells[0]).group(1)] = frozenset(map(unit_of, NAMED.findall(cells[2]))) - FOUNDATION
    assert set(rows) == set(MAY_IMPORT), (
        f"docs/layout.md's table: rows missing {sorted(set(MAY_IMPORT) - set(rows))}, "
        f"rows for no package {sorted(set(rows) - set(MAY_IMPORT))}"
    )
    differ = {unit: sorted(rows[unit]) for unit in MAY_IMPORT if rows[unit] != MAY_IMPORT[unit] - FOUNDATION}
    assert not differ, f"docs/layout.md's table differs from MAY_IMPORT for {differ} ({HOW_TO_CHANGE})"
