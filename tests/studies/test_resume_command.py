"""The resume command an interrupted run prints is the run's own command line, `--set` overrides included.

Tune restores a study's trials from its saved state, but the checks before Ray
starts read the study file; read without the run's overrides they can refuse
or size a different study. No Ray: the command is built and parsed back.
"""

import json
import shlex

import pytest

from rl_tp.cli.runner import RunOptions, check_same_overrides, resume_command
from rl_tp.cli.tune import build_parser
from rl_tp.recording.code_record import read_code_record, record_code
from rl_tp.study.errors import StudyError
from rl_tp.study.load import load_study_file
from tests.study_files import tiny_study

OVERRIDES = ["tp.coeff=0.75", "seeds=[50, 51]", 'env.config.game="space_invaders"']


def test_the_resume_command_repeats_the_runs_overrides_name_and_storage(tmp_path):
    path = tmp_path / "my study.yaml"
    path.write_text(tiny_study("study"))
    study = load_study_file(str(path), OVERRIDES, "my_run")
    options = RunOptions(overrides=OVERRIDES, name="my_run", storage_path=str(tmp_path / "results"))

    words = shlex.split(resume_command(study, options))  # what a shell hands the command when it is pasted
    parsed = build_parser().parse_args(words[words.index("tune") + 1 :])
    assert parsed.config == str(path)
    assert parsed.resume and parsed.overrides == OVERRIDES
    assert parsed.name == "my_run" and parsed.storage_path == str((tmp_path / "results").resolve())


def test_a_run_without_overrides_resumes_without_any(tmp_path):
    path = tmp_path / "study.yaml"
    path.write_text(tiny_study("study"))
    command = resume_command(load_study_file(str(path), []), RunOptions())
    assert " --set " not in command and command.endswith(f"tune {path} --resume")


def _started_study(tmp_path, overrides):
    """A study folder whose code.json records a first run started with `overrides`."""
    path = tmp_path / "study.yaml"
    path.write_text(tiny_study("study"))
    study = load_study_file(str(path), overrides)
    folder = tmp_path / "results" / "study"
    record_code(folder, "PPO", None, resumed=False, overrides=overrides)
    return study, folder


def test_a_resume_that_repeats_the_runs_overrides_is_accepted(tmp_path):
    study, folder = _started_study(tmp_path, OVERRIDES)
    assert read_code_record(folder)["runs"][0]["overrides"] == OVERRIDES
    assert check_same_overrides(study, str(folder), list(OVERRIDES)) is None


@pytest.mark.parametrize("given", [[], ["tp.coeff=0.5"], [*OVERRIDES, "seeds=[52]"]], ids=["none", "other", "more"])
def test_a_resume_with_other_overrides_is_refused_in_one_line(tmp_path, given):
    study, folder = _started_study(tmp_path, OVERRIDES)
    with pytest.raises(StudyError) as error:
        check_same_overrides(study, str(folder), given)
    line = error.value.one_line()
    assert "\n" not in line and line.startswith(f"error: {study.file}: --set: a resumed study keeps the settings")
    assert "--set tp.coeff=0.75" in line and ("no --set" in line if not given else given[-1] in line)


def test_a_study_whose_record_predates_the_overrides_is_not_checked(tmp_path):
    study, folder = _started_study(tmp_path, [])
    record = read_code_record(folder)
    del record["runs"][0]["overrides"]  # as code.json was written before session 28
    (folder / "code.json").write_text(json.dumps(record))
    assert check_same_overrides(study, str(folder), ["tp.coeff=0.5"]) is None
