"""The resume command an interrupted run prints is the run's own command line, `--set` overrides included.

Tune restores a study's trials from its saved state, but the checks before Ray
starts read the study file; read without the run's overrides they can refuse
or size a different study. No Ray: the command is built and parsed back.
"""

import shlex

from rl_tp.cli.runner import RunOptions, resume_command
from rl_tp.cli.tune import build_parser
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
