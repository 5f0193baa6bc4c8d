"""`benchmarks/learning.py --study FILE --analyse-only`: a study's win rates per arm and per seed, as JSON.

The reports of hand-made studies run `learning.main` in this process (a subprocess would spend its
seconds importing Ray and torch); the refusals and the calibration on a real checkpoint run the
script as a user does, so its exit status and stderr are what is checked.
"""

import contextlib
import csv
import importlib
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

from rl_tp.cli import analyze
from rl_tp.recording.code_record import TP_COEFF_UNITS, rl_tp_commit
from rl_tp.recording.tables import EPISODE_COLUMNS
from tests.timescale import scaled

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "learning.py"
sys.path.insert(0, str(SCRIPT.parent))  # learning.py imports its neighbours, as a script does.
learning = importlib.import_module("learning")
GAMES = {  # (tp_coeff, seed) -> the trial's games in order: Win, Loss, Tie.
    (0.0, 0): "LLLLWWWWWW",
    (0.0, 1): "LLLLLLLLWW",
    (0.5, 0): "LLWWWWWWWW",
    (0.5, 1): "LLLLWWWWWW",
}
RETURNS = {"W": 1.0, "L": -1.0, "T": 0.0}
NAMES = {"W": "win", "L": "loss", "T": "tie"}
STEPS_PER_GAME = 100


def write_trials(storage: Path, name: str, trials: dict, env: dict, network: str, report: dict | None = None) -> Path:
    """A finished study in the runner's layout: per trial params.json and episodes.csv, one episode per 100 steps.

    `trials` maps (tp_coeff, seed) to the trial's episodes in order, each (return, outcome); `report` is the
    study file's `report:` section, which the runner records in every params.json.
    """
    env_name = env["id"].replace("/", "-")
    for index, ((coeff, seed), episodes) in enumerate(trials.items()):
        trial = f"A3C_{env_name}_abcde_{index:05d}_{index}_seed={seed},coeff={coeff:.4f}"
        trial_dir = storage / name / trial
        trial_dir.mkdir(parents=True)
        params = {"algorithm": "A3C", "env": env, "network": network, "seed": seed, "tp": {"coeff": coeff}}
        if report is not None:
            params["report"] = report
        (trial_dir / "params.json").write_text(json.dumps(params))
        with (trial_dir / "episodes.csv").open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(EPISODE_COLUMNS)
            for i, (episode_return, outcome) in enumerate(episodes, start=1):
                writer.writerow([trial[:27], i, i * STEPS_PER_GAME, float(i), float(episode_return), 50, outcome])
    study_file = storage / f"{name}.yaml"
    study_file.write_text(f"name: {name}\n")
    return study_file


def write_study(storage: Path, name: str, report: dict | None = None) -> Path:
    """A finished Mini Pommerman study: the games of `GAMES`, each with its outcome."""
    trials = {key: [(RETURNS[game], NAMES[game]) for game in games] for key, games in GAMES.items()}
    env = {"id": "rl_tp/MiniPommerman-v0", "config": {"opponent": "static"}}
    return write_trials(storage, name, trials, env, "paper_pommerman", report)


def analyse_only(study_file: Path, storage: Path, results_dir: Path, *options: str) -> tuple[str, list[dict]]:
    """`learning.py --study FILE --analyse-only` on a finished study: its stdout and its JSON lines (one per arm)."""
    argv = ["learning.py", "--study", str(study_file), "--analyse-only", "--storage-path", str(storage),
            "--results-dir", str(results_dir), *options]  # fmt: skip
    out, saved_argv = io.StringIO(), sys.argv
    sys.argv = argv
    try:
        with contextlib.redirect_stdout(out):
            learning.main()
    finally:
        sys.argv = saved_argv
    return out.getvalue(), [json.loads(line) for line in out.getvalue().splitlines() if line.startswith("{")]


def test_a_finished_study_is_reported_by_win_rate_per_arm_and_per_seed(tmp_path):
    study_file = write_study(tmp_path / "results", "tiny_pommerman")
    out, arms = analyse_only(study_file, tmp_path / "results", tmp_path / "json", "--window", "4", "--target", "0.5")
    assert [a["config"]["tp_coeff"] for a in arms] == [0.0, 0.5]
    baseline, tp = arms
    # A full 4-game window first holds >= 2 wins at game 6 (seed 0: LLWW) and at game 10 (seed 1: LLWW).
    assert baseline["config"]["reached_win_rate_50"] == "2/2" and tp["config"]["reached_win_rate_50"] == "2/2"
    # Final win rate: the share of wins over the last 10% of games, here the last game: a win in every trial.
    assert baseline["figures"]["final_win_rate_mean"] == pytest.approx(1.0)
    # TP wins earlier, so its mean win-rate AUC is higher. P(TP seed > baseline seed) over the 4 pairs:
    # 3 pairs won, and TP seed 1 ties baseline seed 0 (the same games), a tie counting half: 3.5 / 4.
    assert tp["figures"]["win_rate_auc_diff"] > 0
    assert tp["figures"]["win_rate_auc_p_improvement"] == pytest.approx(0.875)
    assert baseline["figures"]["win_rate_auc_diff"] is None  # The baseline is the reference.

    record = json.loads((tmp_path / "json" / "learning_tiny_pommerman.json").read_text())
    assert record["window_games"] == 4 and record["target_win_rate"] == 0.5
    assert "has no code.json" in record["code"]["note"]  # Written by hand, not by the runner: unknown code.
    seeds = {(s["tp_coeff"], s["seed"]): s for s in record["seeds"]}
    assert set(seeds) == set(GAMES)
    assert seeds[(0.0, 0)]["steps_to_win_rate_50"] == 6 * STEPS_PER_GAME
    assert seeds[(0.0, 1)]["steps_to_win_rate_50"] == 10 * STEPS_PER_GAME
    assert seeds[(0.5, 0)]["steps_to_win_rate_50"] == 4 * STEPS_PER_GAME
    for (coeff, seed), s in seeds.items():
        assert s["games"] == len(GAMES[(coeff, seed)])
        curve = s["curve"]
        # The curve starts at the first full window and ends at the last game.
        assert curve["episode"][0] == 4 and curve["episode"][-1] == len(GAMES[(coeff, seed)])
        assert len(curve["env_steps"]) == len(curve["win_rate"]) == len(curve["episode"])
        assert curve["win_rate"][-1] == pytest.approx(GAMES[(coeff, seed)][-4:].count("W") / 4)
    assert "per-seed curves" in out


def test_name_reads_a_study_folder_the_file_does_not_name(tmp_path):
    """A study run with `rl-tp tune FILE --name OTHER` is reported with `--study FILE --name OTHER`."""
    write_study(tmp_path / "results", "renamed_run")
    study_file = tmp_path / "frozen.yaml"
    study_file.write_text("name: frozen\n")  # The folder results/frozen does not exist.
    options = ("--name", "renamed_run", "--window", "4")
    _, arms = analyse_only(study_file, tmp_path / "results", tmp_path / "json", *options)
    assert [a["config"]["study"] for a in arms] == ["renamed_run", "renamed_run"]
    assert (tmp_path / "json" / "learning_renamed_run.json").exists()


def refusal(study_file: Path, storage: Path, results_dir: Path) -> list[str]:
    """`learning.py --study FILE --analyse-only` that must fail writing nothing: its stderr lines."""
    run = subprocess.run(
        [sys.executable, str(SCRIPT), "--study", str(study_file), "--analyse-only",
         "--storage-path", str(storage), "--results-dir", str(results_dir)],
        capture_output=True, text=True, timeout=scaled(300),
    )  # fmt: skip
    assert run.returncode != 0
    assert not results_dir.exists()
    return run.stderr.strip().splitlines()


def test_a_study_without_episodes_is_refused_in_one_line(tmp_path):
    study_file = write_study(tmp_path / "results", "no_episodes")
    for episodes in (tmp_path / "results" / "no_episodes").glob("*/episodes.csv"):
        episodes.write_text(",".join(EPISODE_COLUMNS) + "\n")  # Trials that ended before their first episode.
    assert refusal(study_file, tmp_path / "results", tmp_path / "json") == [
        f"learning.py: {tmp_path / 'results' / 'no_episodes'} has no episodes to report"
    ]


def test_a_folder_without_a_study_is_refused_in_one_line(tmp_path):
    study_file = tmp_path / "results" / "absent.yaml"
    (tmp_path / "results" / "absent").mkdir(parents=True)  # No trial folder in it: the study never started.
    study_file.write_text("name: absent\n")
    (line,) = refusal(study_file, tmp_path / "results", tmp_path / "json")
    assert line.startswith(f"learning.py: {tmp_path / 'results' / 'absent'}: holds no study: ")


def test_a_missing_or_malformed_study_file_is_refused_in_one_line_naming_it(tmp_path):
    missing = tmp_path / "absent.yaml"
    assert refusal(missing, tmp_path / "results", tmp_path / "json") == [
        f"learning.py: error: {missing}: no such file; allowed: a path to an existing .yaml study file"
    ]
    listed = tmp_path / "listed.yaml"
    listed.write_text("- name: listed\n")  # YAML, but a list where the study's keys belong.
    assert refusal(listed, tmp_path / "results", tmp_path / "json") == [
        f"learning.py: error: {listed}: the top level is list, not a mapping; allowed: a YAML mapping of study keys"
    ]


def test_each_tp_seed_reports_its_tp_heads_calibration_on_its_final_checkpoint(pommerman_study, tmp_path):
    run, study_dir = pommerman_study  # One real A3C-TP trial with checkpoints (tests/conftest.py).
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    out = subprocess.run(
        [sys.executable, str(SCRIPT), "--study", str(study_dir.parents[1] / "study.yaml"), "--analyse-only",
         "--storage-path", str(study_dir.parent), "--window", "5", "--calibration-episodes", "3",
         "--results-dir", str(tmp_path)],
        capture_output=True, text=True, timeout=scaled(300), check=True,
    ).stdout  # fmt: skip
    record = json.loads((tmp_path / "learning_pommerman.json").read_text())
    # The runner's code.json travels into the report: this checkout's commit ran it, A3C's default loss.
    assert record["code"]["algorithm"] == "A3C" and record["code"]["loss_reduction"] == "sum"
    assert [run["commit"] for run in record["code"]["runs"]] == [rl_tp_commit()]
    assert record["code"]["tp_coeff_units"] == TP_COEFF_UNITS
    (seed,) = record["seeds"]
    head = seed["tp_calibration"]
    assert head["episodes"] == 3 and head["checkpoint"].startswith("checkpoint_")
    # Every step of the three games falls in one bin of the fraction elapsed; predictions are sigmoids.
    assert sum(head["bins"]["steps"]) == head["steps"] == round(3 * head["mean_episode_length"])
    assert head["bins"]["fraction_elapsed"] == pytest.approx([0.05 + 0.1 * i for i in range(10)])
    assert all(0.0 < p < 1.0 for p in head["bins"]["predicted_mean"] if p is not None)
    assert 0.0 < head["prediction_mean"] < 1.0 and head["prediction_std"] >= 0.0
    assert -1.0 <= head["corr_with_fraction_elapsed"] <= 1.0
    assert "TP head: mean, std, corr" in out


RETURN_CURVES = {  # (tp_coeff, seed) -> the trial's episode returns in order (an env with no winner).
    (0.0, 0): [0, 0, 1, 1, 2, 2, 3, 3, 4, 4],
    (0.0, 1): [0, 0, 0, 0, 1, 1, 1, 1, 2, 2],
    (0.5, 0): [1, 1, 2, 2, 3, 3, 4, 4, 5, 5],
    (0.5, 1): [0, 1, 1, 2, 2, 3, 3, 4, 4, 5],
}


def write_return_study(storage: Path, name: str, report: dict | None = None) -> Path:
    """A finished study of an env without winners: the returns of `RETURN_CURVES`, the outcome column empty."""
    trials = {key: [(value, "") for value in returns] for key, returns in RETURN_CURVES.items()}
    return write_trials(storage, name, trials, {"id": "CartPole-v1"}, "default", report)


def test_a_study_without_winners_is_reported_by_return_per_arm_and_per_seed(tmp_path):
    study_file = write_return_study(tmp_path / "results", "tiny_returns")
    _, arms = analyse_only(study_file, tmp_path / "results", tmp_path / "json", "--window", "4", "--threshold", "2")
    assert [a["benchmark"] for a in arms] == ["learning_return", "learning_return"]
    assert [a["config"]["tp_coeff"] for a in arms] == [0.0, 0.5]
    baseline, tp = arms
    # The 4-episode trailing mean reaches 2 in three of the four trials (seed 1's baseline peaks at 1.5).
    assert baseline["config"]["reached_threshold"] == "1/2" and tp["config"]["reached_threshold"] == "2/2"
    # Final return: the mean of the last 10% of episodes, here the last one (4 and 2; 5 and 5).
    assert baseline["figures"]["final_return_mean"] == pytest.approx(3.0)
    assert tp["figures"]["final_return_diff"] == pytest.approx(2.0)
    assert tp["figures"]["final_return_p_improvement"] == pytest.approx(1.0)  # Every TP seed beats every baseline one.
    assert (
        tp["figures"]["final_return_p_improvement_ci_low"],
        tp["figures"]["final_return_p_improvement_ci_high"],
    ) == (
        1.0,
        1.0,
    )  # However the seeds are resampled.
    # The paper's "lower variance": TP's final returns (5, 5) do not spread, the baseline's (4, 2) do.
    assert tp["figures"]["final_return_std_ratio"] == 0.0
    assert tp["figures"]["final_return_std_ratio_ci_low"] == tp["figures"]["final_return_std_ratio_ci_high"] == 0.0
    assert baseline["figures"]["final_return_diff"] is None  # The baseline is the reference.
    assert (
        baseline["figures"]["final_return_std_ratio"] is None
        and "final_return_p_improvement" not in baseline["figures"]
    )

    record = json.loads((tmp_path / "json" / "learning_tiny_returns.json").read_text())
    assert record["window_episodes"] == 4
    seeds = {(s["tp_coeff"], s["seed"]): s for s in record["seeds"]}
    assert set(seeds) == set(RETURN_CURVES)
    # Trailing means: baseline seed 0 reaches 2 at episode 7 ((1+2+2+3)/4), TP seed 0 at episode 5.
    assert seeds[(0.0, 0)]["steps_to_threshold"] == 7 * STEPS_PER_GAME
    assert seeds[(0.0, 1)]["steps_to_threshold"] is None
    assert seeds[(0.5, 0)]["steps_to_threshold"] == 5 * STEPS_PER_GAME
    for key, s in seeds.items():
        returns = RETURN_CURVES[key]
        assert s["episodes"] == len(returns) and s["final_return"] == returns[-1]
        curve = s["curve"]
        assert curve["episode"][0] == 4 and curve["episode"][-1] == len(returns)
        assert curve["return"][-1] == pytest.approx(sum(returns[-4:]) / 4)
        assert s["max_return"] == pytest.approx(max(curve["return"]))


def analyze_summary(study_dir: Path) -> dict[float, dict]:
    """`rl-tp analyze STUDY` with no scoring flag: its summary.csv rows, by TP coefficient."""
    assert analyze.main([str(study_dir), "--resamples", "50", "--calibration-episodes", "0"]) == 0
    with (study_dir / "analysis" / "summary.csv").open(newline="") as handle:
        return {float(row["tp_coeff"]): row for row in csv.DictReader(handle)}


def test_a_studys_report_keys_make_learning_py_and_analyze_agree_on_steps_to_threshold(tmp_path):
    report = {"threshold": 2.0, "win_rate_target": None, "window": 4}
    study_file = write_return_study(tmp_path / "results", "reported_returns", report)
    _, arms = analyse_only(study_file, tmp_path / "results", tmp_path / "json")  # No --threshold, no --window.
    record = json.loads((tmp_path / "json" / "learning_reported_returns.json").read_text())
    assert record["window_episodes"] == 4
    seeds = {(s["tp_coeff"], s["seed"]): s["steps_to_threshold"] for s in record["seeds"]}
    # The same figures as with `--window 4 --threshold 2` (the test above).
    assert seeds == {(0.0, 0): 700, (0.0, 1): None, (0.5, 0): 500, (0.5, 1): 600}
    summary = analyze_summary(tmp_path / "results" / "reported_returns")
    for arm in arms:
        row = summary[arm["config"]["tp_coeff"]]
        assert float(row["threshold"]) == arm["config"]["threshold"] == 2.0
        assert row["reached_threshold"] == arm["config"]["reached_threshold"]
        assert float(row["steps_to_threshold_mean"]) == arm["figures"]["steps_to_threshold_mean"]
    assert [arm["figures"]["steps_to_threshold_mean"] for arm in arms] == [700, 550]

    # A flag still wins over the study file: a 2-episode window first reaches 3 at episode 8 (baseline seed 0).
    analyse_only(study_file, tmp_path / "results", tmp_path / "json", "--window", "2", "--threshold", "3")
    record = json.loads((tmp_path / "json" / "learning_reported_returns.json").read_text())
    assert record["window_episodes"] == 2
    assert {(s["tp_coeff"], s["seed"]): s["steps_to_threshold"] for s in record["seeds"]}[(0.0, 0)] == 800


def test_a_studys_win_rate_target_makes_learning_py_and_analyze_agree(tmp_path):
    study_file = write_study(tmp_path / "results", "reported_games", {"win_rate_target": 0.75, "window": 4})
    _, arms = analyse_only(study_file, tmp_path / "results", tmp_path / "json")  # No --target, no --window.
    record = json.loads((tmp_path / "json" / "learning_reported_games.json").read_text())
    assert record["window_games"] == 4 and record["target_win_rate"] == 0.75
    # A full 4-game window first holds 3 wins at game 7 (LWWW) in baseline seed 0 and TP seed 1, at game 5 in
    # TP seed 0; never in baseline seed 1 (its last window is LLWW).
    seeds = {(s["tp_coeff"], s["seed"]): s["steps_to_win_rate_75"] for s in record["seeds"]}
    assert seeds == {(0.0, 0): 700, (0.0, 1): None, (0.5, 0): 500, (0.5, 1): 700}
    assert [arm["config"]["reached_win_rate_75"] for arm in arms] == ["1/2", "2/2"]
    summary = analyze_summary(tmp_path / "results" / "reported_games")
    for arm in arms:
        row = summary[arm["config"]["tp_coeff"]]
        assert row["reached_win_rate_75"] == arm["config"]["reached_win_rate_75"]
        for target in ("50", "75", "80"):
            assert float(row[f"steps_to_win_rate_{target}_mean"]) == arm["figures"][f"steps_to_win_rate_{target}_mean"]
    assert [arm["figures"]["steps_to_win_rate_75_mean"] for arm in arms] == [700, 600]
    assert "steps to 75% wins" in (tmp_path / "results" / "reported_games" / "analysis" / "summary.md").read_text()
