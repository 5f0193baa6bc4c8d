"""The docs a user navigates: a short README, links that resolve, and cheap commands that run as written.

Issue 14, item 4: the README stays short (what it is, the two commands, links), every relative
link in README.md and docs/*.md points at a file of this repository, and the commands the docs
show run as written. The cheap ones run here: `rl-tp --help` and every `rl-tp tune ... --dry-run`
(or `python -m rl_tp.tune ... --dry-run`) of a ```bash block, from the repository root.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote

import pytest

from tests.timescale import scaled

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
DOC_FILES = [README, *sorted((REPO / "docs").glob("*.md"))]
MAX_README_LINES = 260

# [text](target) and ![alt](target); a target ends at whitespace or ')' (an optional "title" follows).
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^```(\w*)\s*$")


def _rel(path: Path) -> str:
    return str(path.relative_to(REPO))


def _outside_code(text: str) -> str:
    """The text without fenced code blocks and inline code spans (links are not read there)."""
    lines, fenced = [], False
    for line in text.splitlines():
        if line.startswith("```"):
            fenced = not fenced
            continue
        if not fenced:
            lines.append(re.sub(r"`[^`]*`", "", line))
    return "\n".join(lines)


def _links(path: Path) -> list[str]:
    return LINK.findall(_outside_code(path.read_text(encoding="utf-8")))


def _bash_commands(path: Path) -> list[str]:
    """Each command of the file's ```bash blocks, backslash continuations joined."""
    commands, block, current = [], None, ""
    for line in path.read_text(encoding="utf-8").splitlines():
        fence = FENCE.match(line)
        if fence:
            block = None if block is not None else fence.group(1)
            continue
        if block != "bash":
            continue
        if line.rstrip().endswith("\\"):
            current += line.rstrip()[:-1] + " "
            continue
        current += line
        if current.strip():
            commands.append(current.strip())
        current = ""
    return commands


def _as_python(command: str) -> list[str] | None:
    """The argv that runs a docs `rl-tp tune ... --dry-run` command with this interpreter, or None."""
    words = shlex.split(command, comments=True)
    if "--dry-run" not in words:
        return None
    program = words[0].rsplit("/", 1)[-1]
    if program == "rl-tp" and words[1:2] == ["tune"]:
        return [sys.executable, "-m", "rl_tp.cli", *words[1:]]
    if re.fullmatch(r"python3?", program) and words[1:3] == ["-m", "rl_tp.tune"]:
        return [sys.executable, *words[1:]]
    return None


def _dry_runs() -> list[tuple[str, list[str]]]:
    seen, runs = set(), []
    for path in DOC_FILES:
        for command in _bash_commands(path):
            argv = _as_python(command)
            if argv is not None and tuple(argv) not in seen:
                seen.add(tuple(argv))
                runs.append((f"{_rel(path)}: {command}", argv))
    return runs


DRY_RUNS = _dry_runs()


def test_readme_is_short_and_keeps_the_two_commands():
    text = README.read_text(encoding="utf-8")
    lines = text.count("\n") + (not text.endswith("\n"))
    assert lines <= MAX_README_LINES, f"README.md has {lines} lines; at most {MAX_README_LINES}: move detail into docs/"
    for command in ("make run", "make test"):
        assert command in text, f"README.md no longer mentions `{command}`"


def test_readme_links_every_docs_page():
    linked = {(README.parent / unquote(t.split("#", 1)[0])).resolve() for t in _links(README)}
    missing = [_rel(p) for p in DOC_FILES[1:] if p.resolve() not in linked]
    assert not missing, f"README.md does not link these docs pages: {missing}"


@pytest.mark.parametrize("path", DOC_FILES, ids=_rel)
def test_relative_links_resolve_inside_the_repository(path):
    broken = []
    for target in _links(path):
        if re.match(r"[a-z][a-z0-9+.-]*:", target, re.I) or target.startswith("#"):
            continue  # http(s)://, mailto: ... and anchors within the page
        file_part = unquote(target.split("#", 1)[0])
        resolved = (path.parent / file_part).resolve()
        if REPO not in resolved.parents and resolved != REPO:
            broken.append(f"{target} (outside the repository)")
        elif not resolved.exists():
            broken.append(f"{target} (no such file)")
    assert not broken, f"{_rel(path)}: broken links: {broken}"


def _anchors(path: Path) -> set[str]:
    """GitHub's anchors for the page's headings: lower case, punctuation dropped, spaces to '-'."""
    anchors, fenced = set(), False
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and re.match(r"#{1,6} ", line):
            slug = re.sub(r"[^\w\- ]", "", line.lstrip("#").strip().lower()).replace(" ", "-")
            anchor, n = slug, 0
            while anchor in anchors:
                n += 1
                anchor = f"{slug}-{n}"
            anchors.add(anchor)
    return anchors


@pytest.mark.parametrize("path", DOC_FILES, ids=_rel)
def test_anchors_name_a_heading(path):
    broken = []
    for target in _links(path):
        if re.match(r"[a-z][a-z0-9+.-]*:", target, re.I) or "#" not in target:
            continue
        file_part, anchor = target.split("#", 1)
        page = (path.parent / unquote(file_part)).resolve() if file_part else path
        if page.suffix == ".md" and page.exists() and anchor not in _anchors(page):
            broken.append(target)
    assert not broken, f"{_rel(path)}: links to headings that do not exist: {broken}"


def test_docs_show_dry_runs():
    assert len(DRY_RUNS) >= 2, f"expected the docs to show `rl-tp tune ... --dry-run` commands; found {DRY_RUNS}"


def _run(argv: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=scaled(120))


def test_rl_tp_help_lists_the_subcommands():
    script = Path(sys.executable).parent / "rl-tp"
    argv = [str(script), "--help"] if script.exists() else [sys.executable, "-m", "rl_tp.cli", "--help"]
    run = _run(argv)
    assert run.returncode == 0, run.stderr
    for command in ("tune", "analyze", "evaluate", "bench"):
        assert re.search(rf"^\s+{command}\b", run.stdout, re.M), (
            f"`rl-tp --help` does not list {command}:\n{run.stdout}"
        )


@pytest.mark.parametrize("argv", [argv for _, argv in DRY_RUNS], ids=[name for name, _ in DRY_RUNS])
def test_documented_dry_run_runs_as_written(argv):
    run = _run(argv)
    assert run.returncode == 0, f"{shlex.join(argv)} exited {run.returncode}:\n{run.stdout}\n{run.stderr}"
    assert re.search(r"^\d+ trials?$", run.stdout, re.M), f"no 'N trials' line:\n{run.stdout}"
