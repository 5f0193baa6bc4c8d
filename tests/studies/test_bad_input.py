"""Every bad input is refused with one line naming file, key, line and what is allowed; exit 2; no Ray."""

import os
import re
from pathlib import Path

import pytest
import ray

from rl_tp.tune import main
from tests.study_files import run_cli, tiny_study, write_study

FILE_LEVEL_FORMAT = re.compile(r"^error: (?P<file>[^:]+): (?P<message>[^;]+); allowed: (?P<allowed>.+)$")
LINE_FORMAT = re.compile(
    r"^error: (?P<file>[^:]+): (?P<key>.+?)(?: \(line (?P<line>\d+)\))?: "
    r"(?P<message>.+?)(?:; allowed: (?P<allowed>.+))?$"
)

VALID = tiny_study()
"""A valid 4-trial study; the tests below read its line numbers (tp.coeff on 6, seeds 7, cpus_per_trial 12)."""


def write(tmp_path: Path, text: str, name: str = "study.yaml") -> Path:
    return write_study(tmp_path, text, name)


def refused(capsys, argv, file_level=False):
    """Run the CLI in-process; return the parsed one-line error (and check exit 2, no Ray)."""
    status = main(argv)
    captured = capsys.readouterr()
    assert status == 2, captured
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err + captured.out
    assert not ray.is_initialized()
    match = (FILE_LEVEL_FORMAT if file_level else LINE_FORMAT).match(lines[0])
    assert match, lines[0]
    return match


def test_valid_file_passes_dry_run(tmp_path, capsys):
    assert main([str(write(tmp_path, VALID)), "--dry-run"]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == "4 trials"


def test_missing_file(tmp_path, capsys):
    error = refused(capsys, [str(tmp_path / "nope.yaml"), "--dry-run"], file_level=True)
    assert error["file"].endswith("nope.yaml")
    assert "no such file" in error["message"]


def test_not_yaml(tmp_path, capsys):
    error = refused(capsys, [str(write(tmp_path, "algorithm: [PPO\nseeds: {")), "--dry-run"], file_level=True)
    assert "not valid YAML" in error["message"] and "line" in error["message"]


def test_yaml_that_is_not_a_mapping(tmp_path, capsys):
    error = refused(capsys, [str(write(tmp_path, "- PPO\n- CartPole-v1\n")), "--dry-run"], file_level=True)
    assert "list, not a mapping" in error["message"]


def test_unknown_top_level_key_suggests_closest(tmp_path, capsys):
    error = refused(capsys, [str(write(tmp_path, VALID + "stpo:\n  iterations: 3\n")), "--dry-run"])
    assert error["key"] == "stpo" and error["line"] == "13"
    assert "did you mean 'stop'" in error["message"]
    assert "algorithm" in error["allowed"] and "rllib" in error["allowed"]


def test_unknown_algorithm(tmp_path, capsys):
    error = refused(capsys, [str(write(tmp_path, VALID.replace("PPO", "DQN"))), "--dry-run"])
    assert (error["key"], error["line"]) == ("algorithm", "2")
    assert error["allowed"] == "A3C, IMPALA, APPO, PPO"


def test_unknown_environment(tmp_path, capsys):
    error = refused(capsys, [str(write(tmp_path, VALID.replace("CartPole-v1", "CartPol-v1"))), "--dry-run"])
    assert (error["key"], error["line"]) == ("env.id", "4")
    assert "'CartPol-v1' is not registered" in error["message"] and "CartPole-v1" in error["message"]


@pytest.mark.parametrize(
    "coeff, key, message",
    [
        ("-0.5", "tp.coeff", "must be >= 0, got -0.5"),
        ("lots", "tp.coeff", "must be a number, got the string 'lots'"),
        ("{grid_search: [0.0, -1]}", "tp.coeff.grid_search[1]", "must be >= 0, got -1"),
        ("true", "tp.coeff", "must be a number"),
    ],
)
def test_bad_tp_coeff(tmp_path, capsys, coeff, key, message):
    text = VALID.replace("coeff: {grid_search: [0.0, 0.5]}", f"coeff: {coeff}")
    error = refused(capsys, [str(write(tmp_path, text)), "--dry-run"])
    assert (error["key"], error["line"]) == (key, "6")
    assert message in error["message"]
    assert error["allowed"] == "a number >= 0"


def test_empty_grid_search(tmp_path, capsys):
    text = VALID.replace("coeff: {grid_search: [0.0, 0.5]}", "coeff: {grid_search: []}")
    error = refused(capsys, [str(write(tmp_path, text)), "--dry-run"])
    assert error["key"] == "tp.coeff.grid_search" and error["line"] == "6"
    assert "at least one value" in error["message"]


def test_empty_grid_search_in_rllib_block(tmp_path, capsys):
    text = VALID + "rllib:\n  training:\n    lr: {grid_search: []}\n"
    error = refused(capsys, [str(write(tmp_path, text)), "--dry-run"])
    assert error["key"] == "rllib.training.lr.grid_search" and error["line"] == "15"


# Laid out like test_bad_tp_coeff's table (`duplicates` pairs them); kept apart because each key
# has its own line and its own allowed text, which one merged table would have to carry per row.
@pytest.mark.parametrize(
    "seeds, key, message",
    [
        ("[0, 1.5]", "seeds[1]", "seeds must be integers, got float 1.5"),
        ("[0, one]", "seeds[1]", "seeds must be integers, got the string 'one'"),
        ("[3, 4, 3]", "seeds[2]", "seed 3 repeats seeds[0]"),
        ("3", "seeds", "must be a list of integers"),
    ],
)
def test_bad_seeds(tmp_path, capsys, seeds, key, message):
    error = refused(capsys, [str(write(tmp_path, VALID.replace("seeds: [0, 1]", f"seeds: {seeds}"))), "--dry-run"])
    assert (error["key"], error["line"]) == (key, "7")
    assert message in error["message"]
    assert "distinct integers" in error["allowed"]


@pytest.mark.parametrize("stop", ["", "stop: {}\n", "stop:\n  env_steps: null\n"])
def test_no_stop_criterion(tmp_path, capsys, stop):
    text = VALID.replace("stop:\n  iterations: 2\n", stop)
    error = refused(capsys, [str(write(tmp_path, text)), "--dry-run"])
    assert error["key"] == "stop" and "never end" in error["message"]
    assert error["allowed"] == "env_steps, wall_time_s, target_return, iterations"


def test_stop_criterion_that_is_not_positive(tmp_path, capsys):
    error = refused(capsys, [str(write(tmp_path, VALID)), "--dry-run", "--set", "stop.env_steps=0"])
    assert error["key"] == "stop.env_steps (from --set)" and "must be > 0" in error["message"]


def test_more_cpus_per_trial_than_the_machine_has(tmp_path, capsys):
    storage = tmp_path / "results"
    error = refused(
        capsys, [str(write(tmp_path, VALID)), "--storage-path", str(storage), "--set", "resources.cpus_per_trial=4096"]
    )
    assert error["key"] == "resources.cpus_per_trial (from --set)"
    assert "4096 CPUs per trial, but this machine has" in error["message"]
    assert not storage.exists()


def test_more_cpus_per_trial_than_the_machine_has_names_the_line(tmp_path, capsys):
    error = refused(
        capsys,
        [
            str(write(tmp_path, VALID.replace("cpus_per_trial: 1", "cpus_per_trial: 4096"))),
            "--storage-path",
            str(tmp_path / "r"),
        ],
    )
    assert (error["key"], error["line"]) == ("resources.cpus_per_trial", "12")


def test_unknown_set_key(tmp_path, capsys):
    error = refused(capsys, [str(write(tmp_path, VALID)), "--dry-run", "--set", "tp.cof=0.75"])
    assert error["key"] == "--set tp.cof"
    assert "did you mean 'tp.coeff'" in error["message"]
    assert error["allowed"].startswith("tp.coeff, tp.clip")


def test_unknown_rllib_setting(tmp_path, capsys):
    error = refused(capsys, [str(write(tmp_path, VALID)), "--dry-run", "--set", "rllib.training.learning_rate=0.1"])
    assert error["key"] == "rllib.training.learning_rate (from --set)"
    assert "unknown key" in error["message"] and "lr" in error["allowed"].split(", ")


def test_rllib_setting_owned_by_a_study_key(tmp_path, capsys):
    error = refused(capsys, [str(write(tmp_path, VALID + "rllib:\n  debugging:\n    seed: 3\n")), "--dry-run"])
    assert (error["key"], error["line"]) == ("rllib.debugging.seed", "15")
    assert error["allowed"] == "set seeds instead"


def test_study_level_key_cannot_be_swept(tmp_path, capsys):
    error = refused(
        capsys, [str(write(tmp_path, VALID)), "--dry-run", "--set", "stop.iterations={grid_search: [1, 2]}"]
    )
    assert "cannot be swept" in error["message"]


def test_resume_of_a_folder_without_a_study(tmp_path, capsys):
    (tmp_path / "results" / "tiny").mkdir(parents=True)
    error = refused(capsys, [str(write(tmp_path, VALID)), "--resume", "--storage-path", str(tmp_path / "results")])
    assert error["key"] == "--resume" and "holds no study" in error["message"]


def test_existing_study_folder_is_never_overwritten(tmp_path, capsys):
    folder = tmp_path / "results" / "tiny"
    folder.mkdir(parents=True)
    (folder / "keep.txt").write_text("old results")
    error = refused(capsys, [str(write(tmp_path, VALID)), "--storage-path", str(tmp_path / "results")])
    assert "already exists" in error["message"]
    assert "--resume" in error["allowed"] and "--name" in error["allowed"]
    assert (folder / "keep.txt").read_text() == "old results"


@pytest.mark.parametrize("tracker", ["wandb", "mlflow"])
def test_logging_with_a_tracker_that_is_not_installed(tmp_path, capsys, tracker):
    import importlib.util

    if importlib.util.find_spec(tracker) is not None:
        pytest.skip(f"{tracker} is installed here, so it is not refused")
    error = refused(capsys, [str(write(tmp_path, VALID + f"logging:\n  {tracker}:\n    project: tp\n")), "--dry-run"])
    assert (error["key"], error["line"]) == (f"logging.{tracker}", "14")
    assert f"'{tracker}' package is not installed" in error["message"]
    assert error["allowed"].startswith(f"pip install {tracker}")


def test_unknown_cli_flag_is_one_line_and_status_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main([str(write(tmp_path, VALID)), "--dryrun"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: python -m rl_tp.tune: unrecognized arguments: --dryrun")


def test_as_a_subprocess_no_traceback_and_no_ray_started(tmp_path):
    """The real command: exit 2, one stderr line, and no Ray session directory is created."""
    bad = write(tmp_path, VALID.replace("seeds: [0, 1]", "seeds: [0, 0]"))
    temp_dir = tmp_path / "ray_tmp"
    result = run_cli(
        bad, "--storage-path", tmp_path / "r", env={**os.environ, "RAY_TMPDIR": str(temp_dir)}, timeout=120
    )
    assert result.returncode == 2
    assert result.stdout == ""
    assert (
        result.stderr == f"error: {bad}: seeds[1] (line 7): seed 0 repeats seeds[0]; "
        "allowed: a non-empty list of distinct integers, e.g. [0, 1, 2]\n"
    )
    assert not temp_dir.exists()
