"""`--help` and a wrong path are answered before torch, RLlib or matplotlib are imported.

Those imports took `rl-tp analyze --help`, and `rl-tp analyze` of a folder that does not exist,
about 5 s; the analysis commands now import them only once there is a study or a checkpoint to
work on (their defaults live in `rl_tp.analysis.defaults`, which imports nothing).
"""

import json
import subprocess
import sys

import pytest

from tests.study_files import with_repo_on_path
from tests.timescale import scaled

HEAVY = ("torch", "ray.rllib", "matplotlib")
SCRIPT = """
import contextlib, io, json, sys
from rl_tp.cli import {module} as command
err = io.StringIO()
with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
    try:
        status = command.main({argv!r})
    except SystemExit as exit:
        status = exit.code
print(json.dumps({{"status": status, "stderr": err.getvalue(), "loaded": [m for m in {heavy!r} if m in sys.modules]}}))
"""


def answer(module: str, argv: list[str], cwd) -> dict:
    run = subprocess.run(
        [sys.executable, "-c", SCRIPT.format(module=module, argv=argv, heavy=HEAVY)],
        cwd=cwd,
        env=with_repo_on_path(),
        capture_output=True,
        text=True,
        timeout=scaled(60),
    )
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout.splitlines()[-1])


@pytest.mark.parametrize("module", ["analyze", "evaluate", "probe"])
def test_a_path_that_does_not_exist_is_one_line_before_any_heavy_import(tmp_path, module):
    result = answer(module, ["nothing"], tmp_path)
    assert result["status"] == 2
    assert result["stderr"] == f"error: {tmp_path / 'nothing'}: does not exist\n"
    assert result["loaded"] == []


@pytest.mark.parametrize("module", ["analyze", "evaluate", "probe"])
def test_help_imports_nothing_heavy(tmp_path, module):
    result = answer(module, ["--help"], tmp_path)
    assert result["status"] == 0
    assert result["loaded"] == []
