"""Sweeps beyond grids: sampled settings, `search.num_samples`, a seeded sampler and the ASHA scheduler."""

import json
import math

import pytest
import ray

from rl_tp.study.load import load_study_file
from rl_tp.tune import main
from tests.study_files import read_csv, run_cli, small_batches, tiny_study, trial_dirs, write_study

SEARCH = """\
search:
  num_samples: 3
  seed: 7
  scheduler:
    type: asha
    max_t: 3
    grace_period: 1
    reduction_factor: 2
"""


def search_study(**changes) -> str:
    rllib = {"training": {"lr": {"loguniform": [1.0e-5, 1.0e-3]}, **small_batches(128, 64)["training"]}}
    options = {
        "coeff": "{grid_search: [0.0, 0.5]}",
        "seeds": "[0]",
        "stop": {"iterations": 3},
        "rllib": rllib,
        "extra": SEARCH,
        **changes,
    }
    return tiny_study("search", **options)


def dry_run_lines(capsys, path, *argv):
    status = main([str(path), "--dry-run", *argv])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    assert not ray.is_initialized()
    return captured.out.strip().splitlines()


def fields(line):
    return dict(part.split("=", 1) for part in line.split()[2:])


def test_dry_run_lists_num_samples_of_every_grid_combination(tmp_path, capsys):
    lines = dry_run_lines(capsys, write_study(tmp_path, search_study()))
    assert lines[-1] == "6 trials"  # 3 samples x 2 coefficients x 1 seed
    trials = [fields(line) for line in lines[:-1]]
    assert [t["tp.coeff"] for t in trials] == ["0", "0.5"] * 3
    rates = [float(t["rllib.training.lr"]) for t in trials]
    assert all(1e-5 <= lr <= 1e-3 for lr in rates)
    assert len(set(rates)) == 6, "each trial draws its own learning rate"
    # The same seed draws the same values; another seed others.
    assert dry_run_lines(capsys, tmp_path / "study.yaml") == lines
    other = dry_run_lines(capsys, tmp_path / "study.yaml", "--set", "search.seed=8")
    assert [fields(line)["rllib.training.lr"] for line in other[:-1]] != [t["rllib.training.lr"] for t in trials]


def test_choice_and_uniform_on_tp_options(tmp_path, capsys):
    text = search_study(coeff="{uniform: [0.25, 1.0]}").replace("seeds: [0]", "seeds: [0, 1]")
    text = text.replace(
        "  coeff: {uniform: [0.25, 1.0]}\n", "  coeff: {uniform: [0.25, 1.0]}\n  estimator: {choice: [mean, ema]}\n"
    )
    lines = dry_run_lines(capsys, write_study(tmp_path, text))
    assert lines[-1] == "6 trials"  # 3 samples x 2 seeds
    trials = [fields(line) for line in lines[:-1]]
    assert all(0.25 <= float(t["tp.coeff"]) <= 1.0 for t in trials)
    assert {t["tp.estimator"] for t in trials} <= {"mean", "ema"}
    assert [t["seed"] for t in trials] == ["0", "1"] * 3


def test_the_dry_run_list_is_what_tune_generates(tmp_path):
    """Tune's own generator, as the runner builds it, yields the dry run's trials in the same order."""
    from ray.tune.experiment import Experiment

    from rl_tp.study.trials import expand_trials

    study = load_study_file(str(write_study(tmp_path, search_study())), [])
    kwargs = study.tune_config_kwargs()
    generator = kwargs["search_alg"]
    generator.add_configurations(
        [Experiment("search", run=lambda config: None, config=study.param_space(), num_samples=kwargs["num_samples"])]
    )
    generated = []
    while (trial := generator.next_trial()) is not None:
        generated.append(trial.config)
    assert generated == [settings for _, settings in expand_trials(study)]


def test_asha_scheduler_is_built_from_the_study_file(tmp_path):
    from ray.tune.schedulers import ASHAScheduler

    study = load_study_file(
        str(write_study(tmp_path, search_study())),
        ["search.scheduler.time_attr=env_steps", "search.scheduler.mode=min"],
    )
    scheduler = study.tune_config_kwargs()["scheduler"]
    assert isinstance(scheduler, ASHAScheduler)
    assert (scheduler.metric, scheduler._mode) == ("env_runners/episode_return_mean", "min")
    assert scheduler._time_attr == "env_runners/num_env_steps_sampled_lifetime"
    assert (scheduler._max_t, scheduler._reduction_factor) == (3, 2)


def test_without_search_section_the_grid_is_the_default(tmp_path):
    study = load_study_file(str(write_study(tmp_path, tiny_study())), [])
    kwargs = study.tune_config_kwargs()
    assert kwargs["num_samples"] == 1 and "scheduler" not in kwargs
    assert kwargs["search_alg"].max_concurrent == 0 and not study.samples


# One row per bad search input; rows too long for a line wrap alike, so `duplicates` pairs two
# stretches of this table. A table is still the clearest form for these cases.
@pytest.mark.parametrize(
    "change, key, message, allowed",
    [
        (
            "tp.window={uniform: [1, 10]}",
            "tp.window",
            "uniform samples real numbers",
            "grid_search or choice of its values",
        ),
        (
            "tp.coeff={uniform: [0.5, 0.1]}",
            "tp.coeff.uniform",
            "the low bound 0.5 is not below the high bound 0.1",
            "[low, high] with low < high",
        ),
        ("tp.coeff={uniform: [-1, 0.5]}", "tp.coeff.uniform[0]", "must be >= 0, got -1", "a number >= 0"),
        (
            "rllib.training.lr={loguniform: [0, 0.1]}",
            "rllib.training.lr.loguniform[0]",
            "loguniform needs bounds > 0",
            "numbers > 0, e.g. [1.0e-5, 1.0e-3]",
        ),
        (
            "tp.estimator={choice: [mean, emma]}",
            "tp.estimator.choice[1]",
            "unknown value 'emma' (did you mean 'ema'?)",
            "mean, ema",
        ),
        ("search.num_samples=0", "search.num_samples", "must be >= 1, got 0", "an integer >= 1"),
        ("search.scheduler.type=hyperband", "search.scheduler.type", "unknown value 'hyperband'", "asha"),
        (
            "search.scheduler.mode=maximum",
            "search.scheduler.mode",
            "unknown value 'maximum' (did you mean 'max'?)",
            "max, min",
        ),
        ("search.scheduler.grace_period=5", "search.scheduler.grace_period", "5 is past max_t 3", "a number in (0, 3]"),
        ("stop.iterations={choice: [1, 2]}", "stop.iterations", "cannot be swept", "a single value"),
    ],
)
def test_bad_search_input_is_one_line(tmp_path, capsys, change, key, message, allowed):
    path = write_study(tmp_path, search_study())
    assert main([str(path), "--dry-run", "--set", change]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith(f"error: {path}: {key} (from --set): ")
    assert message in err[0] and err[0].endswith(f"; allowed: {allowed}")


def test_samples_of_a_study_that_samples_nothing_are_refused(tmp_path, capsys):
    path = write_study(tmp_path, tiny_study(extra="search:\n  num_samples: 3\n"))
    assert main([str(path), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {path}: search.num_samples (line 14): 3 samples, but no setting is sampled")


def test_unknown_search_keys_suggest_the_closest(tmp_path, capsys):
    path = write_study(tmp_path, search_study())
    assert main([str(path), "--dry-run", "--set", "search.scheduler.maxt=3"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--set search.scheduler.maxt: unknown key (did you mean 'search.scheduler.max_t'?)" in err


def test_a_tiny_asha_search_runs_the_dry_run_trials(tmp_path, capsys):
    """A real 2-sample search on CartPole under ASHA: the trials run are the ones the dry run listed."""
    text = search_study(coeff=0.5).replace("num_samples: 3", "num_samples: 2")
    path = write_study(tmp_path, text)
    planned = sorted(float(fields(line)["rllib.training.lr"]) for line in dry_run_lines(capsys, path)[:-1])
    run = run_cli(path, "--storage-path", tmp_path / "results", "--no-dashboard", timeout=400)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    trials = trial_dirs(tmp_path / "results" / "search")
    assert len(trials) == 2
    ran = sorted(json.loads((d / "params.json").read_text())["rllib"]["training"]["lr"] for d in trials)
    assert all(math.isclose(a, b, rel_tol=1e-12) for a, b in zip(ran, planned, strict=False)), (ran, planned)
    for trial_dir in trials:
        iterations = [int(r["training_iteration"]) for r in read_csv(trial_dir / "progress.csv")]
        assert iterations == list(range(1, len(iterations) + 1)) and 1 <= len(iterations) <= 3
