"""`--resume` of a study started before the layout split is refused in one line, before Ray starts.

Commit 9615948 split `rl_tp/experiment` into `rl_tp.study`, `rl_tp.recording` and `rl_tp.cli`.
Tune pickles a study's callbacks and trial-name functions into `STUDY/tuner.pkl` under their
module names, so a study started by the code before it (b3fcf2c) holds, among Tune's own
objects, `rl_tp.experiment.trials.trial_name`, `rl_tp.experiment.episodes.EpisodesCsvCallback`
and the other callbacks below (read from the `tuner.pkl` of a study run with b3fcf2c's code).
Unpickling it with today's code failed with a traceback from `pickle` after Ray had started.

`write_tuner_state` writes that file as Tune does: the same Tune objects, holding today's
callbacks and functions under the module names the old code gave them.
"""

import contextlib
import pickle
import re
import sys
import types
from pathlib import Path

import pytest
import ray
from ray.tune import RunConfig, TuneConfig

from rl_tp.cli.runner import check_resumable
from rl_tp.recording.episodes import EpisodesCsvCallback
from rl_tp.recording.metrics import TPMetricsCallback
from rl_tp.recording.progress import BudgetCallback
from rl_tp.recording.progress_csv import ResumableCSVLoggerCallback
from rl_tp.recording.tensorboard import ScalarTBXLoggerCallback
from rl_tp.study import trials
from rl_tp.study.errors import StudyError
from rl_tp.study.load import load_study_file
from rl_tp.tune import main
from tests.study_files import study_in_tmp, tiny_study

BEFORE_THE_SPLIT = {
    "rl_tp.experiment.trials": (trials.trial_name, trials.trial_dirname),
    "rl_tp.experiment.progress": (BudgetCallback,),
    "rl_tp.experiment.episodes": (EpisodesCsvCallback,),
    "rl_tp.experiment.metrics": (TPMetricsCallback,),
    "rl_tp.experiment.progress_csv": (ResumableCSVLoggerCallback,),
    "rl_tp.experiment.tensorboard": (ScalarTBXLoggerCallback,),
}
"""Module -> the objects of today's code that Tune pickled under that module's name before the split."""

ONE_LINE = re.compile(r"^error: (?P<file>[^:]+): --resume: (?P<message>.+?); allowed: (?P<allowed>.+)$")


TODAY = {
    thing.__name__: thing
    for thing in (
        trials.trial_name,
        trials.trial_dirname,
        BudgetCallback,
        EpisodesCsvCallback,
        TPMetricsCallback,
        ResumableCSVLoggerCallback,
        ScalarTBXLoggerCallback,
    )
}
"""The same objects where they live today, by name."""


def under_module(thing, module: str):
    """`thing` (a class or a function) as a copy that pickle names `module.<name>`."""
    if isinstance(thing, type):
        return type(thing.__name__, (thing,), {"__module__": module, "__qualname__": thing.__name__})
    copy = types.FunctionType(thing.__code__, thing.__globals__, thing.__name__, thing.__defaults__)
    copy.__module__, copy.__qualname__ = module, thing.__name__
    return copy


@contextlib.contextmanager
def named_as(layout: dict[str, tuple]):
    """Today's objects by name, those in `layout` as copies in made-up modules of those names (only while inside)."""
    named, modules = dict(TODAY), {}
    for module_name, things in layout.items():
        module = modules[module_name] = types.ModuleType(module_name)
        for thing in things:
            named[thing.__name__] = copy = under_module(thing, module_name)
            setattr(module, thing.__name__, copy)
    parents = {name.rsplit(".", 1)[0] for name in modules if "." in name} - set(sys.modules) - set(modules)
    modules.update({name: types.ModuleType(name) for name in parents})
    sys.modules.update(modules)
    try:
        yield named
    finally:
        for name in modules:
            del sys.modules[name]


def write_tuner_state(study_dir: Path, layout: dict[str, tuple]) -> None:
    """`STUDY/tuner.pkl` as Tune writes it (its keys, TuneConfig, RunConfig), rl_tp's objects named as `layout` says."""
    with named_as(layout) as named:
        state = {
            "_tune_config": TuneConfig(
                trial_name_creator=named["trial_name"], trial_dirname_creator=named["trial_dirname"]
            ),
            "_run_config": RunConfig(
                name=study_dir.name,
                storage_path=str(study_dir.parent),
                callbacks=[
                    named["BudgetCallback"]({"training_iteration": 2}),
                    named["EpisodesCsvCallback"](),
                    named["TPMetricsCallback"](),
                    named["ResumableCSVLoggerCallback"](),
                    named["ScalarTBXLoggerCallback"](),
                ],
            ),
            "_is_restored": False,
            "__trainable_name": "PPO",
            "__flattened_param_space_keys": ["algorithm", "env/id", "seed", "tp/coeff"],
        }
        study_dir.mkdir(parents=True)
        (study_dir / "tuner.pkl").write_bytes(pickle.dumps(state))


def test_resuming_a_study_from_before_the_layout_split_is_refused_in_one_line(tmp_path_factory, capsys):
    config, storage, study_dir = study_in_tmp(tmp_path_factory, tiny_study("old_layout"), "old_layout")
    write_tuner_state(study_dir, BEFORE_THE_SPLIT)
    # Tune itself cannot read it: this is the traceback users got.
    with pytest.raises(ModuleNotFoundError, match="No module named 'rl_tp.experiment'"):
        pickle.loads((study_dir / "tuner.pkl").read_bytes())

    status = main([str(config), "--resume", "--storage-path", str(storage)])
    captured = capsys.readouterr()
    assert status == 2, captured
    assert not ray.is_initialized(), "the study is refused before Ray starts"
    assert captured.out == "" and "Traceback" not in captured.err
    (line,) = captured.err.strip().splitlines()
    error = ONE_LINE.match(line)
    assert error, line
    assert error["file"] == str(config)
    # Why: the saved state names a package that the split removed.
    assert error["message"] == (
        f"{study_dir} cannot be resumed by this rl-tp: it was started by an older one, and Tune's saved state "
        "(tuner.pkl) names rl_tp.experiment, which the layout split (commit 9615948) divided into rl_tp.study, "
        "rl_tp.recording and rl_tp.cli"
    )
    # What to do: resume it with the last commit before the split, or start it anew; analyze still reads it.
    allowed = error["allowed"]
    assert "(git worktree add ../rl-tp-old b3fcf2c, then PYTHONPATH=../rl-tp-old " in allowed
    assert f" tune {config} --resume --storage-path {storage})" in allowed
    assert "--name NEW_NAME" in allowed and allowed.endswith(f"analyze {study_dir}")


def test_a_study_saved_by_todays_layout_passes_the_check(tmp_path):
    study_dir = tmp_path / "results" / "today"
    write_tuner_state(study_dir, {})
    assert check_resumable(_study(tmp_path), str(study_dir), "rl-tp tune study.yaml --resume") is None


def test_another_missing_rl_tp_module_is_named_without_the_splits_advice(tmp_path):
    study_dir = tmp_path / "results" / "moved"
    write_tuner_state(study_dir, {"rl_tp.recording.gone": (EpisodesCsvCallback,)})
    with pytest.raises(StudyError) as refused:
        check_resumable(_study(tmp_path), str(study_dir), "rl-tp tune study.yaml --resume")
    line = refused.value.one_line()
    assert "Tune's saved state (tuner.pkl) names rl_tp.recording.gone;" in line
    assert "a checkout of it in ../rl-tp-old, then PYTHONPATH=../rl-tp-old rl-tp tune study.yaml --resume" in line
    assert "b3fcf2c" not in line and "9615948" not in line


def test_a_missing_module_outside_rl_tp_is_not_blamed_on_rl_tp(tmp_path):
    study_dir = tmp_path / "results" / "foreign"
    write_tuner_state(study_dir, {"someone_elses_callbacks": (EpisodesCsvCallback,)})
    with pytest.raises(ModuleNotFoundError, match="someone_elses_callbacks"):
        check_resumable(_study(tmp_path), str(study_dir), "rl-tp tune study.yaml --resume")


def _study(folder: Path):
    """A valid study (`check_resumable` names its file in the error)."""
    path = folder / "study.yaml"
    path.write_text(tiny_study("study"))
    return load_study_file(str(path), [])
