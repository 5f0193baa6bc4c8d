"""`benchmarks/study_archive.py`: a study's finished trials carried in git, and the study completed from them.

On the suite's real tiny quickstart study (tests/conftest.py: A3C vs A3C-TP on CartPole, 2 seeds,
checkpoints every iteration), read through a study file that holds the fixture's settings.
"""

import importlib
import json
import shlex
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

import pandas as pd
import pytest
import yaml

from rl_tp.analysis.study import finished_only, load_results
from rl_tp.analysis.summary import trial_scores
from rl_tp.cli import tune
from rl_tp.recording.code_record import rl_tp_commit
from tests.conftest import QUICKSTART_ENV_STEPS
from tests.timescale import scaled

REPO = Path(__file__).resolve().parents[2]
BENCHMARKS = REPO / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))  # study_archive.py imports learning.py as its neighbour, as a script does.
study_archive = importlib.import_module("study_archive")

CALIBRATION_EPISODES = 3


def study_file_of_the_fixture(folder: Path) -> Path:
    """tune_configs/quickstart.yaml with the fixture's `--set`s written in: the file whose trials it ran."""
    settings = yaml.safe_load((REPO / "tune_configs" / "quickstart.yaml").read_text())
    settings["name"] = "tiny"
    settings["stop"]["env_steps"] = QUICKSTART_ENV_STEPS
    settings["rllib"]["reporting"]["min_time_s_per_iteration"] = 1
    settings["checkpoint"]["frequency"] = 1
    path = folder / "tiny.yaml"
    path.write_text(yaml.safe_dump(settings, sort_keys=False))
    return path


def archive(capsys, *argv) -> tuple[int, str, str]:
    """`study_archive.py ARGV` in this process: its exit status, stdout and stderr."""
    status = study_archive.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture
def finished(quickstart_study, tmp_path):
    run, study_dir = quickstart_study
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert len(finished_only(load_results(study_dir)).trials) == 4
    return study_dir, study_file_of_the_fixture(tmp_path)


def test_pack_keeps_what_the_analysis_reads_and_each_tp_heads_calibration(finished, tmp_path, capsys):
    study_dir, study_file = finished
    status, out, _ = archive(
        capsys, "pack", study_file, study_dir, "--archive-dir", tmp_path / "archive",
        "--calibration-episodes", CALIBRATION_EPISODES,
    )  # fmt: skip
    assert status == 0 and out.strip() == f"{tmp_path / 'archive'}: 4 of 4 cells archived"
    with tarfile.open(tmp_path / "archive" / "tiny.tar.gz") as tar:
        names = sorted(tar.getnames())
        files = {name: tar.extractfile(name).read() for name in names}
    trials = sorted(p.name for p in study_dir.iterdir() if (p / "params.json").exists())
    tp_trials = [t for t in trials if json.loads((study_dir / t / "params.json").read_text())["tp"]["coeff"] > 0]
    expected = ["code.json"] + [f"{t}/{f}" for t in trials for f in ("episodes.csv", "params.json", "progress.csv")]
    assert names == sorted(expected + [f"{t}/tp_calibration.json" for t in tp_trials])  # No checkpoint travels.
    assert len(tp_trials) == 2
    for trial in trials:  # The runner's files as written; progress.csv cut to its read columns, every row kept.
        assert files[f"{trial}/episodes.csv"] == (study_dir / trial / "episodes.csv").read_bytes()
        original = pd.read_csv(study_dir / trial / "progress.csv")
        kept = pd.read_csv(pd.io.common.BytesIO(files[f"{trial}/progress.csv"]))
        assert {"done", "training_iteration", "env_runners/num_env_steps_sampled_lifetime"} <= set(kept.columns)
        assert set(kept.columns) < set(original.columns) and len(kept) == len(original)
        pd.testing.assert_frame_equal(kept, original[list(kept.columns)])
    for trial in tp_trials:
        head = json.loads(files[f"{trial}/tp_calibration.json"])
        newest = load_results(study_dir).trials.set_index("trial").loc[trial, "checkpoint"]
        assert head["episodes"] == CALIBRATION_EPISODES and head["checkpoint"] == Path(newest).name
        assert sum(head["bins"]["steps"]) == head["steps"] > 0 and -1.0 <= head["corr_with_fraction_elapsed"] <= 1.0


def test_an_unpacked_study_is_reported_as_the_study_tune_wrote(finished, tmp_path, capsys):
    study_dir, study_file = finished
    archive(capsys, "pack", study_file, study_dir, "--archive-dir", tmp_path / "archive", "--calibration-episodes", 2)
    status, out, _ = archive(capsys, "unpack", study_file, "--archive-dir", tmp_path / "archive", "--into", tmp_path)
    assert status == 0 and out.strip() == f"{tmp_path / 'tiny'}: 4 trials from {tmp_path / 'archive'}"
    original, unpacked = load_results(study_dir), load_results(tmp_path / "tiny")
    assert unpacked.trials["finished"].tolist() == [True] * 4 and unpacked.trials["checkpoint"].isna().all()
    pd.testing.assert_frame_equal(unpacked.episodes, original.episodes)
    pd.testing.assert_frame_equal(unpacked.iterations, original.iterations)
    assert [r["run"] for r in unpacked.code["runs"]] == ["tiny"] * len(original.code["runs"])
    assert unpacked.code["algorithm"] == original.code["algorithm"] == "A3C"

    subprocess.run(
        [sys.executable, str(BENCHMARKS / "learning.py"), "--study", str(study_file), "--analyse-only",
         "--storage-path", str(tmp_path), "--results-dir", str(tmp_path / "json"), "--window", "5"],
        capture_output=True, text=True, timeout=scaled(300), check=True,
    )  # fmt: skip
    report = json.loads((tmp_path / "json" / "learning_tiny.json").read_text())
    scores = trial_scores(original, 5).set_index(["tp_coeff", "seed"])["final_return"]
    assert {(s["tp_coeff"], s["seed"]): s["final_return"] for s in report["seeds"]} == pytest.approx(scores.to_dict())
    for seed in report["seeds"]:  # The stored calibration (2 games), not a roll-out of the default 50.
        assert (seed["tp_coeff"] == 0) == ("tp_calibration" not in seed)
        if seed["tp_coeff"] > 0:
            trial = next(
                p for p in (tmp_path / "tiny").iterdir() if p.name.endswith(f"seed={seed['seed']},coeff=0.5000")
            )
            assert seed["tp_calibration"] == json.loads((trial / "tp_calibration.json").read_text())
            assert seed["tp_calibration"]["episodes"] == 2


def test_frozen_play_of_every_final_checkpoint_travels_into_the_report(finished, tmp_path, capsys):
    # Both arms: each trial's final checkpoint played with its weights held, 2 games greedy and 2 sampled.
    study_dir, study_file = finished
    argv = ["--archive-dir", tmp_path / "archive", "--calibration-episodes", 0, "--frozen-episodes", 2]
    assert archive(capsys, "pack", study_file, study_dir, *argv)[0] == 0
    with tarfile.open(tmp_path / "archive" / "tiny.tar.gz") as tar:
        played = {n.split("/")[0]: json.loads(tar.extractfile(n).read()) for n in tar.getnames() if "frozen" in n}
    newest = load_results(study_dir).trials.set_index("trial")["checkpoint"]
    assert sorted(played) == sorted(newest.index) and len(played) == 4
    for trial, record in played.items():
        assert record["checkpoint"] == Path(newest[trial]).name and record["episodes"] == 2
        assert record["commit"] == rl_tp_commit() and list(record["modes"]) == ["greedy", "sampled"]
        for mode in record["modes"].values():  # CartPole: +1 a step, so a return is the game's length.
            assert len(mode["returns"]) == 2 and mode["return_mean"] == pytest.approx(sum(mode["returns"]) / 2)
            assert mode["length_mean"] == pytest.approx(mode["return_mean"]) and min(mode["returns"]) >= 8

    archive(capsys, "unpack", study_file, "--archive-dir", tmp_path / "archive", "--into", tmp_path)
    subprocess.run(
        [sys.executable, str(BENCHMARKS / "learning.py"), "--study", str(study_file), "--analyse-only",
         "--storage-path", str(tmp_path), "--results-dir", str(tmp_path / "json"), "--window", "5",
         "--calibration-episodes", "0"],
        capture_output=True, text=True, timeout=scaled(300), check=True,
    )  # fmt: skip
    report = json.loads((tmp_path / "json" / "learning_tiny.json").read_text())
    greedy = {}
    for seed in report["seeds"]:  # The stored play, read without --frozen-episodes: no checkpoint travelled.
        trial = next(t for t in played if t.endswith(f"seed={seed['seed']},coeff={seed['tp_coeff']:.4f}"))
        assert seed["frozen_play"] == played[trial]
        greedy.setdefault(seed["tp_coeff"], []).append(played[trial]["modes"]["greedy"]["return_mean"])
    baseline, tp = (next(a["figures"] for a in report["arms"] if a["config"]["tp_coeff"] == c) for c in (0.0, 0.5))
    assert baseline["frozen_greedy_seeds"] == tp["frozen_greedy_seeds"] == 2
    assert baseline["frozen_greedy_return"] == pytest.approx(sum(greedy[0.0]) / 2)
    assert tp["frozen_greedy_difference"] == pytest.approx(sum(greedy[0.5]) / 2 - sum(greedy[0.0]) / 2)
    assert "frozen_greedy_difference" not in baseline and 0.0 <= tp["frozen_sampled_p_improvement"] <= 1.0


def test_a_study_folder_with_checkpoints_plays_its_trials_only_when_asked(finished):
    study_dir, _ = finished
    study = load_results(study_dir)
    trial, checkpoint = study.trials[["trial", "checkpoint"]].iloc[0]
    learning_frozen = importlib.import_module("learning_frozen")
    assert learning_frozen.with_frozen_play({"seed": 0}, study, trial, 0) == {"seed": 0}  # Nothing stored, none asked.
    played = learning_frozen.with_frozen_play({"seed": 0}, study, trial, 1)["frozen_play"]
    assert played["checkpoint"] == Path(checkpoint).name and played["episodes"] == 1
    assert [len(mode["returns"]) for mode in played["modes"].values()] == [1, 1]


def test_missing_prints_the_runs_that_complete_the_study_and_pack_refuses_a_cell_held_twice(finished, tmp_path, capsys):
    study_dir, study_file = finished
    part = tmp_path / "results" / "tiny_part"
    shutil.copytree(study_dir, part)
    (tp_seed_1,) = [p for p in part.iterdir() if p.name.endswith("seed=1,coeff=0.5000")]
    for path in tp_seed_1.iterdir():  # As a trial that has just started: its params.json, no results yet.
        if path.name != "params.json":
            shutil.rmtree(path) if path.is_dir() else path.unlink()
    archive(capsys, "pack", study_file, part, "--archive-dir", tmp_path / "archive", "--calibration-episodes", 0)

    status, out, err = archive(capsys, "missing", study_file, "--archive-dir", tmp_path / "archive")
    assert status == 0 and err.strip() == f"study_archive.py: {tmp_path / 'archive'}: 3 of 4 cells archived"
    (command,) = out.strip().splitlines()
    argv = shlex.split(command)
    assert argv[:3] == ["python", "-m", "rl_tp.tune"] and "--set" in argv and argv[-2:] == ["--storage-path", "results"]
    assert argv[argv.index("--name") + 1] == "tiny_tp0.5"
    assert tune.main(argv[3:] + ["--dry-run"]) == 0  # The printed run is exactly the cell the archive lacks.
    listed = capsys.readouterr().out.strip().splitlines()
    assert listed == ["trial 1: algorithm=A3C env=CartPole-v1 tp.coeff=0.5 seed=1", "1 trials"]

    status, _, err = archive(capsys, "pack", study_file, study_dir, "--archive-dir", tmp_path / "archive")
    assert status == 2 and len(err.strip().splitlines()) == 1
    assert "tp.coeff=0.0 is already archived by run tiny_part" in err and "study_archive.py missing" in err
    assert sorted(p.name for p in (tmp_path / "archive").iterdir()) == ["tiny_part.tar.gz"]  # Nothing half-written.


def test_a_run_of_another_setting_and_a_used_folder_are_refused_in_one_line(finished, tmp_path, capsys):
    study_dir, study_file = finished
    quickstart = REPO / "tune_configs" / "quickstart.yaml"  # Its reporting interval is 2 s, the fixture's 1 s.
    status, _, err = archive(capsys, "pack", quickstart, study_dir, "--archive-dir", tmp_path / "archive")
    assert status == 2 and len(err.strip().splitlines()) == 1
    assert f"its settings are none of {quickstart}'s trials" in err and not (tmp_path / "archive").exists()

    archive(capsys, "pack", study_file, study_dir, "--archive-dir", tmp_path / "archive", "--calibration-episodes", 0)
    (tmp_path / "tiny").mkdir()
    (tmp_path / "tiny" / "notes.txt").write_text("mine")
    status, _, err = archive(capsys, "unpack", study_file, "--archive-dir", tmp_path / "archive", "--into", tmp_path)
    assert status == 2 and err.strip().endswith("already exists and is not empty; allowed: a new folder "
                                                "(remove it, or pass --into another folder)")  # fmt: skip
    status, _, err = archive(capsys, "pack", study_file, tmp_path / "nowhere", "--archive-dir", tmp_path / "archive")
    assert status == 2 and "nowhere: no such run folder" in err

    with tarfile.open(tmp_path / "archive" / "stray.tar.gz", "w:gz") as tar:  # A member that would leave the folder.
        tar.add(study_dir / "code.json", arcname="../code.json")
    status, _, err = archive(capsys, "missing", study_file, "--archive-dir", tmp_path / "archive")
    assert status == 2 and "stray.tar.gz: holds '../code.json', not written by `pack`" in err


GAMES_PPO = REPO / "tune_configs" / "minatar_games_ppo.yaml"


def archive_holding(folder: Path, study_file: Path, holds) -> Path:
    """An archive (one run) with the params.json of every cell of `study_file` that `holds(swept)` picks."""
    _, cells = study_archive.study_cells(study_file)
    folder.mkdir()
    with tarfile.open(folder / "done.tar.gz", "w:gz") as tar:
        for index, cell in enumerate(c for c in cells if holds(dict(c.swept))):
            study_archive._tar_add(tar, f"trial_{index}/params.json", json.dumps(cell.settings).encode())
    return folder


def test_missing_lists_the_runs_in_the_grids_order_and_ends_each_line_before_the_count(tmp_path):
    """As the PPO games study stood: Breakout and Freeway archived, Seaquest but its TP seeds 43-44."""

    def held(swept):
        game = swept["env.config.game"]
        return game in ("breakout", "freeway") or (
            game == "seaquest" and (swept["tp.coeff"] == 0 or swept["seed"] < 43)
        )

    folder = archive_holding(tmp_path / "archive", GAMES_PPO, held)
    run = subprocess.run(
        [sys.executable, str(BENCHMARKS / "study_archive.py"), "missing", str(GAMES_PPO), "--archive-dir", str(folder)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=scaled(300), cwd=REPO,
    )  # fmt: skip
    assert run.returncode == 0, run.stdout
    *commands, count = run.stdout.splitlines()
    assert run.stdout.endswith("\n") and count == f"study_archive.py: {folder}: 28 of 50 cells archived"
    names = [shlex.split(command)[shlex.split(command).index("--name") + 1] for command in commands]
    # The study's games are breakout, asterix, freeway, seaquest, space_invaders (Tune: arm by arm).
    assert names == [
        "minatar_games_ppo_asterix",
        "minatar_games_ppo_seaquest_tp0.5",
        "minatar_games_ppo_space_invaders",
    ]
    assert "--set 'seeds=[43, 44]'" in commands[1] and "--set 'seeds=[40, 41, 42, 43, 44]'" in commands[2]


def test_missing_prints_no_command_line_for_a_complete_archive(tmp_path, capsys):
    folder = archive_holding(tmp_path / "archive", GAMES_PPO, lambda swept: True)
    status, out, err = archive(capsys, "missing", GAMES_PPO, "--archive-dir", folder)
    assert (status, out, err) == (0, "", f"study_archive.py: {folder}: 50 of 50 cells archived\n")


def test_packing_a_run_again_plays_no_checkpoint_twice(finished, tmp_path, capsys, monkeypatch):
    study_dir, study_file = finished
    argv = ["--archive-dir", tmp_path / "archive", "--calibration-episodes", 2, "--frozen-episodes", 1]
    assert archive(capsys, "pack", study_file, study_dir, *argv)[0] == 0
    first = (tmp_path / "archive" / "tiny.tar.gz").read_bytes()

    def played_again(checkpoint, episodes):
        raise AssertionError(f"{checkpoint} was played a second time")

    monkeypatch.setattr(study_archive, "tp_head_calibration", played_again)
    monkeypatch.setattr(study_archive, "frozen_play", played_again)
    assert archive(capsys, "pack", study_file, study_dir, *argv)[0] == 0
    assert (tmp_path / "archive" / "tiny.tar.gz").read_bytes() == first  # the same tarball, byte for byte
    with pytest.raises(AssertionError, match="played a second time"):  # more frozen games asked: played anew
        archive(capsys, "pack", study_file, study_dir, *argv[:-1], 2)
