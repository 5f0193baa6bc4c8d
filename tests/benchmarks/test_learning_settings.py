"""`benchmarks/learning.py --study` on a study over several games: per game and arm, and over the games.

Hand-made study folders (no Ray): every trial plays 10 episodes of one constant return, so its
final return and its AUC are that return, and every figure below is known exactly.
"""

import argparse
import importlib
import io
import json
import shutil
import sys
from pathlib import Path

import pytest

from rl_tp.analysis.study import load_results
from rl_tp.analysis.summary import trial_scores
from rl_tp.recording.tables import EPISODE_COLUMNS
from tests.benchmarks.test_learning_study import RETURN_CURVES, learning, refusal, write_return_study

learning_games = importlib.import_module("learning_games")  # Beside learning.py, on the path it put there.

ENV_ID = "rl_tp/MinAtar-v0"
RETURNS = {  # game -> (baseline seeds' returns, TP seeds' returns); each trial's return is constant.
    "breakout": ([2.0, 4.0], [6.0, 8.0]),  # every TP seed beats every baseline seed: P(improvement) 1
    "freeway": ([1.0, 3.0], [1.0, 3.0]),  # the same seeds: 0.5
    "asterix": ([4.0, 6.0], [2.0, 4.0]),  # 1 of 4 pairs tied, the rest lost: 0.125
}
P_IMPROVEMENT = {"breakout": 1.0, "freeway": 0.5, "asterix": 0.125}
RANDOM = {"breakout": 1.0, "freeway": 0.0, "asterix": 2.0}
EPISODES = 10
STEPS_PER_EPISODE = 100


def write_games(storage: Path, name: str, returns: dict = RETURNS, report: dict | None = None) -> Path:
    """A finished A3C study over MinAtar games in the runner's layout: params.json and episodes.csv per trial."""
    index = 0
    for game, arms in returns.items():
        for coeff, values in zip((0.0, 0.5), arms, strict=True):
            for seed, value in enumerate(values):
                trial = f"A3C_rl_tp-MinAtar-v0_abcde_{index:05d}_{index}_game={game},seed={seed},coeff={coeff:.4f}"
                trial_dir = storage / name / trial
                trial_dir.mkdir(parents=True)
                params = {
                    "algorithm": "A3C",
                    "env": {"id": ENV_ID, "config": {"game": game, "max_episode_steps": 10000}},
                    "network": "minatar",
                    "seed": seed,
                    "tp": {"coeff": coeff},
                    "report": report or {"threshold": None, "win_rate_target": None, "window": 4},
                }
                (trial_dir / "params.json").write_text(json.dumps(params))
                rows = [",".join(EPISODE_COLUMNS)]
                rows += [f"{trial[:27]},{i},{i * STEPS_PER_EPISODE},{float(i)},{value},50," for i in range(1, 11)]
                (trial_dir / "episodes.csv").write_text("\n".join(rows) + "\n")
                index += 1
    study_file = storage / f"{name}.yaml"
    study_file.write_text(f"name: {name}\n")
    return study_file


def write_random(path: Path, scores: dict = RANDOM) -> Path:
    """Random-play rows as benchmarks/minatar_random.py prints them, its table after them (to be skipped)."""
    lines = [
        json.dumps({
            "benchmark": "minatar_random",
            "config": {"env_id": ENV_ID, "env_config": {"game": game, "max_episode_steps": 10000}, "game": game},
            "figures": {"return_mean": value, "episodes": 1000},
        })
        for game, value in scores.items()
    ]  # fmt: skip
    path.write_text("\n".join([*lines, "", "game  episodes  return"]) + "\n")
    return path


def report(monkeypatch, capsys, study_file: Path, tmp_path: Path, *options: str) -> tuple[str, list[dict], dict]:
    """`learning.py --study FILE --analyse-only ...`, in this process: stdout, its JSON lines, the results file."""
    argv = ["learning.py", "--study", str(study_file), "--analyse-only", "--storage-path", str(study_file.parent),
            "--results-dir", str(tmp_path / "json"), "--aggregate-resamples", "200", *options]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    learning.main()
    out = capsys.readouterr().out
    rows = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    name = study_file.stem
    return out, rows, json.loads((tmp_path / "json" / f"learning_{name}.json").read_text())


def test_each_game_and_arm_is_reported_and_the_aggregate_is_over_games(monkeypatch, capsys, tmp_path):
    study_file = write_games(tmp_path / "results", "games")
    random = write_random(tmp_path / "random.jsonl")
    out, rows, record = report(monkeypatch, capsys, study_file, tmp_path, "--random-scores", str(random))

    arms = [r for r in rows if r["benchmark"] == "learning_return"]
    assert [(a["config"]["label"], a["config"]["tp_coeff"]) for a in arms] == [
        (game, coeff) for game in ("asterix", "breakout", "freeway") for coeff in (0.0, 0.5)
    ]
    for arm in arms:
        game, coeff, f = arm["config"]["label"], arm["config"]["tp_coeff"], arm["figures"]
        baseline, tp = RETURNS[game]
        mine = tp if coeff else baseline
        assert arm["config"]["setting"] == f"A3C {ENV_ID} config.game={game}"
        assert f["final_return_mean"] == pytest.approx(sum(mine) / 2) and f["auc_mean"] == pytest.approx(sum(mine) / 2)
        # No threshold in the study file: per game, the baseline's mean final return.
        assert arm["config"]["threshold"] == pytest.approx(sum(baseline) / 2)
        if coeff:
            assert f["final_return_diff"] == pytest.approx((sum(tp) - sum(baseline)) / 2)
            assert f["final_return_p_improvement"] == pytest.approx(P_IMPROVEMENT[game])
            assert f["auc_p_improvement"] == pytest.approx(P_IMPROVEMENT[game])
            assert f["final_return_p_improvement_ci_low"] <= P_IMPROVEMENT[game]
            assert P_IMPROVEMENT[game] <= f["final_return_p_improvement_ci_high"]
            assert f["final_return_diff_ci_low"] <= f["final_return_diff"] <= f["final_return_diff_ci_high"]
        else:
            assert f["final_return_diff"] is None and "final_return_p_improvement" not in f
    # Every seed of breakout's TP arm and the baseline's better seed reach 3 on their first full window.
    breakout_tp = next(a for a in arms if a["config"]["label"] == "breakout" and a["config"]["tp_coeff"])
    assert breakout_tp["config"]["reached_threshold"] == "2/2"
    assert breakout_tp["figures"]["steps_to_threshold_mean"] == STEPS_PER_EPISODE

    # Over the games: P(improvement) is the mean over games of the per-game figures (rliable's definition).
    aggregate = record["aggregate"]
    assert aggregate["normalisation"]["method"] == "random_to_baseline"
    assert aggregate["normalisation"]["per_setting"]["breakout"] == {"zero": 1.0, "one": 3.0}
    assert aggregate["excluded"] == []
    baseline_arm, tp_arm = aggregate["arms"]
    assert (baseline_arm["arm"], tp_arm["arm"]) == ("A3C", "A3C-TP")
    assert tp_arm["runs_per_setting"] == 2 and tp_arm["iqm_settings"] == ["asterix", "breakout", "freeway"]
    improvement = tp_arm["figures"]["final_return_p_improvement"]
    assert improvement == pytest.approx(sum(P_IMPROVEMENT.values()) / 3)
    assert tp_arm["figures"]["auc_p_improvement"] == pytest.approx(improvement)
    assert tp_arm["figures"]["final_return_p_improvement_ci_low"] <= improvement
    assert improvement <= tp_arm["figures"]["final_return_p_improvement_ci_high"]
    # IQM of (return - random) / (baseline mean - random): the middle four of six normalised scores.
    # Baseline: 0.5, 1.5 | 0.5, 1.5 | 2/3, 4/3 -> (0.5 + 2/3 + 4/3 + 1.5) / 4 = 1.
    # TP: 2.5, 3.5 | 0.5, 1.5 | 0, 2/3 -> (0.5 + 2/3 + 1.5 + 2.5) / 4 = 31/24.
    for arm, iqm in ((baseline_arm, 1.0), (tp_arm, 31 / 24)):
        f = arm["figures"]
        assert f["iqm_normalised_final_return"] == pytest.approx(iqm)
        assert f["iqm_normalised_final_return_ci_low"] <= iqm <= f["iqm_normalised_final_return_ci_high"]
    aggregate_rows = [r for r in rows if r["benchmark"] == "learning_return_aggregate"]
    assert [r["figures"] for r in aggregate_rows] == [baseline_arm["figures"], tp_arm["figures"]]

    # The per-game tables, and every seed with its game.
    tables = {t["label"]: t for t in record["settings"]}
    assert set(tables) == set(RETURNS) and tables["breakout"]["random_return"] == 1.0
    assert [a["tp_coeff"] for a in tables["freeway"]["arms"]] == [0.0, 0.5]
    assert tables["freeway"]["arms"][1]["figures"]["final_return_p_improvement"] == 0.5
    assert len(record["seeds"]) == 12 and {s["label"] for s in record["seeds"]} == set(RETURNS)
    assert all(s["final_return"] == s["curve"]["return"][-1] for s in record["seeds"])
    assert Path(record["figure"]).name == "learning_games.png" and Path(record["figure"]).stat().st_size > 0

    # The table: one row per game and arm, then the aggregate.
    lines = out.splitlines()
    assert sum(line.startswith(("asterix ", "breakout ", "freeway ")) for line in lines) == 6
    assert any(line.startswith("breakout") and "A3C-TP" in line and "1.00" in line for line in lines)
    assert any(line.startswith("all (3)") and "A3C-TP" in line and "IQM 1.29" in line for line in lines)


def test_without_random_scores_the_baseline_mean_is_the_scale(monkeypatch, capsys, tmp_path):
    study_file = write_games(tmp_path / "results", "games_baseline")
    _, _, record = report(monkeypatch, capsys, study_file, tmp_path, "--figure", str(tmp_path / "curves.png"))
    aggregate = record["aggregate"]
    assert aggregate["normalisation"]["method"] == "baseline" and aggregate["normalisation"]["random_scores"] is None
    assert aggregate["normalisation"]["per_setting"]["asterix"] == {"zero": 0.0, "one": 5.0}
    # return / baseline mean. Baseline: 2/3, 4/3 | 0.5, 1.5 | 0.8, 1.2 -> (2/3 + 0.8 + 1.2 + 4/3) / 4 = 1.
    # TP: 2, 8/3 | 0.5, 1.5 | 0.4, 0.8 -> (0.5 + 0.8 + 1.5 + 2) / 4 = 1.2.
    iqm = [arm["figures"]["iqm_normalised_final_return"] for arm in aggregate["arms"]]
    assert iqm == pytest.approx([1.0, 1.2])
    assert record["settings"][0]["random_return"] is None
    assert record["figure"] == str(tmp_path / "curves.png") and (tmp_path / "curves.png").exists()


def mark_done(trial_dir: Path, done: bool, env_steps: int) -> None:
    """Tune's one-line progress.csv for the trial: its last result, `done` or not, at `env_steps`."""
    columns = "training_iteration,env_runners/num_env_steps_sampled_lifetime,done"
    (trial_dir / "progress.csv").write_text(f"{columns}\n1,{env_steps},{done}\n")


def test_an_unfinished_trial_is_left_out_of_the_table_with_a_note(monkeypatch, capsys, tmp_path):
    study_file = write_games(tmp_path / "results", "games_running")
    trials = sorted((tmp_path / "results" / "games_running").iterdir())
    for trial in trials:
        mark_done(trial, True, 1_000)
    running = next(t for t in trials if "game=breakout,seed=1,coeff=0.5" in t.name)
    mark_done(running, False, 300)
    monkeypatch.setattr(sys, "stderr", stderr := io.StringIO())
    _, rows, record = report(monkeypatch, capsys, study_file, tmp_path)
    note = f"{running.name}: not finished (at 300 env steps); left out until the study is resumed"
    assert stderr.getvalue().splitlines() == [f"learning.py: note: {note}"]
    assert record["notes"] == [note]
    breakout_tp = next(r for r in rows if r.get("config", {}).get("label") == "breakout" and r["config"]["tp_coeff"])
    # Only seed 0 (a constant 6) is scored: the running seed 1 (8) would have made the mean 7.
    assert breakout_tp["config"]["seeds"] == 1 and breakout_tp["figures"]["final_return_mean"] == pytest.approx(6.0)
    assert all(seed["seed"] != 1 or seed["label"] != "breakout" or seed["tp_coeff"] == 0 for seed in record["seeds"])


def test_a_study_with_no_finished_trial_is_refused_in_one_line(tmp_path):
    study_file = write_games(tmp_path / "results", "games_started")
    for trial in (tmp_path / "results" / "games_started").iterdir():
        mark_done(trial, False, 300)
    assert refusal(study_file, tmp_path / "results", tmp_path / "json") == [
        f"learning.py: {tmp_path / 'results' / 'games_started'} has no finished trial to report yet; "
        "continue it with --resume"
    ]


def study_scores(tmp_path: Path, name: str, returns: dict = RETURNS):
    write_games(tmp_path / "results", name, returns)
    return trial_scores(load_results(tmp_path / "results" / name), window=4)


def test_a_game_whose_baseline_is_not_above_random_play_is_left_out_of_the_iqm_only(tmp_path):
    scores = study_scores(tmp_path, "excluded")
    labels = learning_games.setting_labels(sorted(scores["setting"].unique()))
    random = {setting: {**RANDOM, "freeway": 5.0}[label] for setting, label in labels.items()}
    args = argparse.Namespace(aggregate_resamples=200, random_scores=Path("random.jsonl"))
    aggregate = learning_games.aggregate_report(scores, labels, random, args)
    (excluded,) = aggregate["excluded"]
    assert excluded["label"] == "freeway" and "not above the zero of the scale 5" in excluded["reason"]
    baseline_arm, tp_arm = aggregate["arms"]
    assert tp_arm["iqm_settings"] == ["asterix", "breakout"]
    # Baseline 0.5, 1.5 | 2/3, 4/3 -> (2/3 + 4/3) / 2 = 1; TP 2.5, 3.5 | 0, 2/3 -> (2/3 + 2.5) / 2 = 19/12.
    assert baseline_arm["figures"]["iqm_normalised_final_return"] == pytest.approx(1.0)
    assert tp_arm["figures"]["iqm_normalised_final_return"] == pytest.approx(19 / 12)
    # The probability of improvement needs no scale: still over all three games.
    assert tp_arm["p_improvement_settings"] == ["asterix", "breakout", "freeway"]
    assert tp_arm["figures"]["final_return_p_improvement"] == pytest.approx(sum(P_IMPROVEMENT.values()) / 3)


def test_each_arm_is_cut_to_its_smallest_seed_count_over_the_games(tmp_path):
    uneven = {**RETURNS, "breakout": ([2.0, 4.0, 9.0], [6.0, 8.0])}  # A third baseline seed on one game only.
    scores = study_scores(tmp_path, "uneven", uneven)
    labels = learning_games.setting_labels(sorted(scores["setting"].unique()))
    args = argparse.Namespace(aggregate_resamples=200, random_scores=None)
    baseline_arm, tp_arm = learning_games.aggregate_report(scores, labels, None, args)["arms"]
    assert baseline_arm["runs_per_setting"] == 2 and tp_arm["runs_per_setting"] == 2
    # The lowest two seeds are kept (seed 2's 9 is left out), so the aggregate is the even study's.
    assert tp_arm["figures"]["final_return_p_improvement"] == pytest.approx(sum(P_IMPROVEMENT.values()) / 3)


def test_setting_labels_name_what_differs():
    assert learning_games.setting_labels(
        [f"A3C {ENV_ID} config.game=breakout", f"A3C {ENV_ID} config.game=freeway"]
    ) == {
        f"A3C {ENV_ID} config.game=breakout": "breakout",
        f"A3C {ENV_ID} config.game=freeway": "freeway",
    }
    two_keys = ["A3C x game=a lr=1", "A3C x game=b lr=2"]
    assert learning_games.setting_labels(two_keys) == {two_keys[0]: "game=a lr=1", two_keys[1]: "game=b lr=2"}


def test_random_scores_must_name_every_game_once(tmp_path):
    rows = learning_games.read_random_scores(write_random(tmp_path / "random.jsonl", {"breakout": 1.0}))
    environments = {"s1": f"{ENV_ID} config.game=breakout", "s2": f"{ENV_ID} config.game=seaquest"}
    with pytest.raises(SystemExit) as refused:
        learning_games.random_returns(environments, rows, tmp_path / "random.jsonl")
    assert str(refused.value) == (
        f"learning.py: --random-scores {tmp_path / 'random.jsonl'}: no row for {ENV_ID} config.game=seaquest; "
        "one row per setting is needed"
    )
    breakout = {"s1": f"{ENV_ID} config.game=breakout"}
    assert learning_games.random_returns(breakout, rows, tmp_path / "random.jsonl") == {"s1": 1.0}
    (tmp_path / "empty.jsonl").write_text("not json\n")
    with pytest.raises(SystemExit, match="no random-play row"):
        learning_games.read_random_scores(tmp_path / "empty.jsonl")


def test_a_single_setting_study_keeps_todays_json(monkeypatch, capsys, tmp_path):
    study_file = write_return_study(tmp_path / "results", "one_setting")
    _, rows, record = report(monkeypatch, capsys, study_file, tmp_path, "--window", "4", "--threshold", "2")
    assert set(record) == {"study", "code", "notes", "window_episodes", "arms", "seeds"}
    # What could not be read (this hand-made study has no progress.csv); no trial is left out.
    assert record["notes"] == load_results(tmp_path / "results" / "one_setting").problems
    assert record["notes"] and not any("not finished" in note for note in record["notes"])
    assert [r["benchmark"] for r in rows] == ["learning_return", "learning_return"]
    for arm in record["arms"]:
        assert set(arm["config"]) == {
            "study", "study_file", "tp_coeff", "seeds", "window_episodes", "threshold", "reached_threshold", "verdict",
        }  # fmt: skip
    # TP's arm adds P(improvement) with its interval; both have the spread ratio (the baseline's None).
    assert set(record["arms"][1]["figures"]) == set(record["arms"][0]["figures"]) | {
        f"{metric}_p_improvement{suffix}"
        for metric in ("final_return", "auc")
        for suffix in ("", "_ci_low", "_ci_high")
    }
    assert {"final_return_std_ratio", "final_return_std_ratio_ci_low", "final_return_std_ratio_ci_high"} <= set(
        record["arms"][0]["figures"]
    )
    assert {(s["tp_coeff"], s["seed"]) for s in record["seeds"]} == set(RETURN_CURVES)
    assert all("setting" not in s for s in record["seeds"])
    assert not (tmp_path / "json" / "learning_one_setting.png").exists()


def test_the_figure_has_one_panel_per_game_side_by_side(tmp_path):
    from matplotlib.collections import PathCollection

    from rl_tp.analysis.figures import settings_side_by_side_figure

    write_games(tmp_path / "results", "panels")
    study = load_results(tmp_path / "results" / "panels")
    figure = settings_side_by_side_figure(study, 4, learning_games.setting_labels(study.settings))
    assert [ax.get_title() for ax in figure.axes] == ["asterix", "breakout", "freeway"]
    for ax in figure.axes:
        assert ax.get_xlabel() == "env steps"
        assert [text.get_text() for text in ax.get_legend().get_texts()] == ["A3C (n=2)", "A3C-TP (n=2)"]
        assert not any(isinstance(c, PathCollection) for c in ax.collections)  # Bands only, no single episodes.


def test_an_arms_tp_head_calibration_is_the_mean_over_its_rolled_out_seeds():
    def seed(corr, mean, std):
        return {"tp_calibration": {"corr_with_fraction_elapsed": corr, "prediction_mean": mean, "prediction_std": std}}

    figures = learning_games.head_figures([seed(0.9, 0.4, 0.2), seed(0.5, 0.6, 0.1), {"tp_calibration": None}])
    assert figures == pytest.approx({
        "tp_head_seeds": 2,
        "tp_head_corr_with_fraction_elapsed_mean": 0.7,
        "tp_head_prediction_mean": 0.5,
        "tp_head_prediction_std_mean": 0.15,
    })  # fmt: skip
    assert learning_games.head_figures([{}, {}]) == {}  # No seed rolled out (a baseline, or --calibration-episodes 0).


SPREAD = {  # game -> (baseline seeds' returns, TP seeds' returns): five distinct seeds, so the bootstrap has work.
    "asterix": ([4.0, 6.5, 5.0, 9.0, 7.5], [3.0, 8.0, 4.5, 6.0, 10.0]),
    "breakout": ([2.0, 3.5, 4.0, 6.5, 9.0], [3.0, 5.5, 6.0, 8.5, 11.0]),
    "freeway": ([1.0, 7.0, 3.0, 2.5, 5.0], [2.0, 1.5, 6.0, 4.0, 3.5]),
}


def test_adding_a_game_changes_no_other_games_numbers(monkeypatch, capsys, tmp_path):
    """Each game draws its bootstrap from a generator of its own: asterix, sorted first, moves nothing."""
    two = {game: SPREAD[game] for game in ("breakout", "freeway")}
    _, _, before = report(monkeypatch, capsys, write_games(tmp_path / "results", "two", two), tmp_path)
    _, _, after = report(monkeypatch, capsys, write_games(tmp_path / "results", "three", SPREAD), tmp_path)
    before_tables = {table["label"]: table["arms"] for table in before["settings"]}
    after_tables = {table["label"]: table["arms"] for table in after["settings"]}
    assert set(after_tables) == {"asterix", "breakout", "freeway"}
    for game in ("breakout", "freeway"):
        assert after_tables[game] == before_tables[game]
        tp = before_tables[game][1]["figures"]
        assert tp["final_return_ci_low"] < tp["final_return_mean"] < tp["final_return_ci_high"]  # A real interval.


def test_a_settings_bootstrap_seed_is_its_name_and_the_studys_seed_in_every_process():
    # SHA-256 of the name, not hash(), which PYTHONHASHSEED changes from process to process.
    assert learning_games.setting_seeds("A3C rl_tp/MinAtar-v0 config.game=breakout") == (2895081042, 159634289)
    assert learning_games.setting_seeds("A3C rl_tp/MinAtar-v0 config.game=breakout", seed=1) != (
        learning_games.setting_seeds("A3C rl_tp/MinAtar-v0 config.game=breakout")
    )


def test_rescore_recomputes_a_reports_figures_from_its_json_alone(monkeypatch, capsys, tmp_path):
    study_file = write_games(tmp_path / "results", "kept", SPREAD)
    _, _, record = report(
        monkeypatch, capsys, study_file, tmp_path, "--random-scores", str(write_random(tmp_path / "r"))
    )
    path = tmp_path / "json" / "learning_kept.json"
    stale = record | {  # Figures from an older bootstrap, here none at all.
        "arms": [arm | {"figures": {}} for arm in record["arms"]],
        "aggregate": record["aggregate"] | {"arms": []},
        "settings": [table | {"arms": []} for table in record["settings"]],
    }
    path.write_text(json.dumps(stale))
    shutil.rmtree(tmp_path / "results")  # The trials are gone; only the JSON is left.
    monkeypatch.setattr(sys, "argv", ["learning.py", "--rescore", str(path)])
    learning.main()
    rescored = json.loads(path.read_text())
    for key in ("settings", "aggregate", "seeds", "code", "notes", "figure"):
        assert rescored[key] == record[key], key
    assert [arm["figures"] for arm in rescored["arms"]] == [arm["figures"] for arm in record["arms"]]
    assert [arm["config"] for arm in rescored["arms"]] == [arm["config"] for arm in record["arms"]]


def test_rescore_refuses_a_json_of_one_setting_in_one_line(monkeypatch, tmp_path):
    path = tmp_path / "learning_one.json"
    path.write_text(json.dumps({"study": "one", "arms": [], "seeds": []}))
    monkeypatch.setattr(sys, "argv", ["learning.py", "--rescore", str(path)])
    with pytest.raises(SystemExit) as refused:
        learning.main()
    assert str(refused.value) == (
        f"learning.py: --rescore {path}: not the JSON of a study over several settings (no `settings`)"
    )
