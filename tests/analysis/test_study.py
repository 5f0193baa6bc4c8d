"""`load_results` on synthetic study folders: tidy columns, order, running studies, bad input."""

import json

import pytest

from rl_tp.analysis import AnalysisError, load_results
from rl_tp.analysis.study import EPISODE_COLUMNS, ITERATION_COLUMNS, finished_only


def test_episodes_and_iterations_are_tidy_and_in_order(make_study):
    study_dir = make_study({(0.0, 0): range(12), (0.5, 0): range(100, 110), (0.5, 1): range(200, 207)})
    study = load_results(study_dir)
    assert len(study.trials) == 3 and study.problems == []
    assert list(study.episodes.columns[: len(EPISODE_COLUMNS)]) == EPISODE_COLUMNS
    assert list(study.iterations.columns[: len(ITERATION_COLUMNS)]) == ITERATION_COLUMNS
    assert {"tp_loss", "tp_prediction_target_corr"} <= set(study.iterations.columns)
    tp = study.episodes[(study.episodes["tp_coeff"] == 0.5) & (study.episodes["seed"] == 1)]
    assert tp["episode_return"].tolist() == list(range(200, 207))
    assert tp["episode"].tolist() == list(range(1, 8))
    assert tp["env_steps"].tolist() == [100.0] * 5 + [200.0] * 2
    assert set(study.episodes["setting"]) == {"A3C CartPole-v1"}
    assert sorted(study.iterations.loc[study.iterations["tp_coeff"] == 0.5, "tp_loss"].dropna()) == pytest.approx(
        [0.5, 0.5, 1, 1]
    )


def test_settings_split_by_environment_config_but_not_by_coefficient_or_seed(make_study):
    make_study({(0.0, 0): [1, 2], (0.5, 0): [3, 4]}, env_id="rl_tp/PaperAtari-v0", env_config={"game": "Pong"})
    study_dir = make_study(
        {(0.0, 0): [5, 6], (0.5, 0): [7, 8]}, env_id="rl_tp/PaperAtari-v0", env_config={"game": "Breakout"}
    )
    study = load_results(study_dir)
    assert study.environments == ["rl_tp/PaperAtari-v0 config.game=Breakout", "rl_tp/PaperAtari-v0 config.game=Pong"]
    assert study.settings == [
        "A3C rl_tp/PaperAtari-v0 config.game=Breakout",
        "A3C rl_tp/PaperAtari-v0 config.game=Pong",
    ]
    assert study.trials.groupby("setting")["tp_coeff"].apply(sorted).tolist() == [[0.0, 0.5], [0.0, 0.5]]


def test_a_running_study_with_partial_files_is_read_without_error(make_study):
    study_dir = make_study({(0.0, 0): range(10), (0.5, 0): range(10), (0.5, 1): range(10), (0.0, 1): range(3)})
    trials = sorted(p for p in study_dir.iterdir())
    with (trials[0] / "episodes.csv").open("a") as handle:
        handle.write("A3C_x,3,300.0,4.5,12")  # a row being written right now
    (trials[1] / "episodes.csv").write_text("")
    (trials[2] / "progress.csv").unlink()
    (trials[3] / "params.json").write_text('{"algorithm": "A3')  # cut off mid-write
    study = load_results(study_dir)
    assert len(study.trials) == 3
    assert len(study.episodes) == 20  # the half row, the empty file and the broken trial add none
    assert len(study.iterations[study.iterations["trial"] == trials[2].name]) == 0
    joined = " ".join(study.problems)
    assert (
        "episodes.csv is empty" in joined
        and "params.json unreadable" in joined
        and "no iteration results yet" in joined
    )


def test_a_trial_is_finished_only_when_its_last_result_says_done_and_finished_only_leaves_out_the_rest(make_study):
    make_study({(0.0, 0): range(10)}, done=True)
    make_study({(0.0, 1): range(10)}, done=False)  # running or interrupted at 200 env steps
    study_dir = make_study({(0.5, 0): range(10)})  # no `done` column: cannot say
    study = load_results(study_dir)
    finished = dict(zip(study.trials["seed"].astype(str) + "/" + study.trials["tp_coeff"].astype(str),
                        study.trials["finished"], strict=True))  # fmt: skip
    assert finished == {"0/0.0": True, "1/0.0": False, "0/0.5": None}

    kept = finished_only(study)
    unfinished = study.trials.loc[study.trials["seed"] == 1, "trial"].iloc[0]
    assert unfinished not in set(kept.trials["trial"]) | set(kept.episodes["trial"]) | set(kept.iterations["trial"])
    assert len(kept.trials) == 2 and len(kept.episodes) == 20 and len(kept.iterations) == 4
    assert kept.problems[-1] == f"{unfinished}: not finished (at 200 env steps); left out until the study is resumed"
    assert finished_only(kept) is kept  # nothing more to leave out: the same study back
    assert len(study.trials) == 3  # the study read is not changed


def test_plain_rllib_params_are_understood(make_study):
    study_dir = make_study({(0.0, 0): [1, 2]})
    trial = next(study_dir.iterdir())
    (trial / "params.json").write_text(
        json.dumps({"env": "CartPole-v1", "seed": 7, "learner_config_dict": {"tp_coeff": 0.25}})
    )
    study = load_results(study_dir)
    assert study.trials[["algorithm", "environment", "tp_coeff", "seed"]].iloc[0].tolist() == [
        "A3C",
        "CartPole-v1",
        0.25,
        7,
    ]


@pytest.mark.parametrize(
    "layout, message",
    [
        ("missing", "does not exist"),
        ("file", "is not a folder"),
        ("empty", "holds no study"),
        ("trial", "is one trial's folder"),
    ],
)
def test_a_path_that_is_not_a_study_is_refused_naming_it(tmp_path, make_study, layout, message):
    path = tmp_path / "x"
    if layout == "file":
        path.write_text("not a study")
    elif layout == "empty":
        path.mkdir()
    elif layout == "trial":
        path = next(make_study({(0.0, 0): [1.0]}).iterdir())
    with pytest.raises(AnalysisError) as error:
        load_results(path)
    assert error.value.one_line().startswith(f"error: {path}: ") and message in error.value.one_line()
    assert "\n" not in error.value.one_line()
