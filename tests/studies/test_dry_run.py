"""`--dry-run` on the shipped study files: valid, and the trial counts the paper's design implies."""

from pathlib import Path

import pytest
import ray

from rl_tp.tune import main

CONFIGS = Path(__file__).resolve().parents[2] / "tune_configs"

EXPECTED_TRIALS = {
    "quickstart.yaml": 2 * 2,  # 2 coefficients x 2 seeds
    "atari.yaml": 6 * 2 * 3,  # 6 games x 2 coefficients x 3 seeds
    "atari_lambda_sensitivity.yaml": 2 * 4 * 3,  # 2 games x 4 coefficients x 3 seeds
    "bipedalwalker.yaml": 2 * 3,
    "bipedalwalker_check.yaml": 2,  # issue 35: the A3C baseline in the authors' setting x 2 tuning seeds
    "bipedalwalker_eval.yaml": 2 * 5,  # issue 35: A3C vs A3C-TP on the frozen setting, 5 evaluation seeds
    "pommerman_static.yaml": 2 * 3,
    "pommerman_static_6x6.yaml": 2 * 5,  # the workstation study: 2 coefficients x 5 evaluation seeds
    "minatar_breakout.yaml": 2 * 5,  # the second domain: 2 coefficients x 5 evaluation seeds
    "minatar_breakout_lambda.yaml": 5 * 3,  # the lambda_TP sweep: the baseline and 4 coefficients x 3 seeds
    "minatar_games_check.yaml": 5 * 2,  # issue 24: the A3C baseline on the five games x 2 tuning seeds
    "minatar_games.yaml": 5 * 2 * 5,  # issue 24: 5 games x 2 coefficients x 5 evaluation seeds
    "minatar_games_ppo_check.yaml": 5 * 2,  # issue 24: the PPO baseline on the five games x 2 tuning seeds
    "minatar_games_ppo.yaml": 5 * 2 * 5,  # issue 24: PPO vs PPO-TP, 5 games x 2 coefficients x 5 seeds
    "pommerman_rule_based.yaml": 2 * 3,
    "impala_atari.yaml": 6 * 2 * 3,
}


def dry_run(capsys, *argv):
    status = main([*map(str, argv), "--dry-run"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    assert not ray.is_initialized(), "--dry-run must not start Ray"
    return captured.out.strip().splitlines()


def test_every_config_file_is_covered():
    assert sorted(p.name for p in CONFIGS.glob("*.yaml")) == sorted(EXPECTED_TRIALS)


@pytest.mark.parametrize("name", sorted(EXPECTED_TRIALS))
def test_every_study_file_says_what_units_tp_coeff_is_in(name):
    """lambda_TP means different weights under different losses: each file says which, before its `tp:` section."""
    text = (CONFIGS / name).read_text()
    if "\ntp:" in text:
        head = text[: text.index("\ntp:")]
        assert "Units: tp.coeff is lambda_TP in the paper's units" in head, f"{name}: no units comment before tp:"


@pytest.mark.parametrize("name", sorted(EXPECTED_TRIALS))
def test_config_dry_run_lists_every_trial(capsys, name):
    lines = dry_run(capsys, CONFIGS / name)
    count = EXPECTED_TRIALS[name]
    assert lines[-1] == f"{count} trials"
    trials = lines[:-1]
    assert len(trials) == count
    assert len(set(line.split(":", 1)[1] for line in trials)) == count  # every trial is a distinct combination
    for line in trials:
        for field in ("algorithm=", "env=", "tp.coeff=", "seed="):
            assert field in line, line


def test_atari_trials_cover_every_game_coefficient_and_seed(capsys):
    trials = dry_run(capsys, CONFIGS / "atari.yaml")[:-1]
    games = {"Pong", "Breakout", "CrazyClimber", "Qbert", "BeamRider", "SpaceInvaders"}
    combos = set()
    for line in trials:
        fields = dict(part.split("=", 1) for part in line.split()[2:])
        assert fields["algorithm"] == "A3C" and fields["env"] == "rl_tp/PaperAtari-v0"
        combos.add((fields["env.config.game"], fields["tp.coeff"], fields["seed"]))
    assert combos == {(g, c, s) for g in games for c in ("0", "0.5") for s in ("0", "1", "2")}


def test_set_shrinks_a_study(capsys):
    lines = dry_run(
        capsys,
        CONFIGS / "atari.yaml",
        "--set",
        "seeds=[0]",
        "--set",
        "env.config.game=Pong",
        "--set",
        "stop.wall_time_s=600",
    )
    assert lines[-1] == "2 trials"
    assert lines[0] == "trial 1: algorithm=A3C env=rl_tp/PaperAtari-v0 tp.coeff=0 seed=0"


def test_set_can_sweep_an_rllib_setting(capsys):
    lines = dry_run(capsys, CONFIGS / "quickstart.yaml", "--set", "rllib.training.lr={grid_search: [0.001, 0.0005]}")
    assert lines[-1] == "8 trials"
    assert sum("rllib.training.lr=0.0005" in line for line in lines) == 4


def test_set_reads_exponent_notation_as_a_number(capsys):
    from rl_tp.study.load import load_study_file

    study = load_study_file(str(CONFIGS / "quickstart.yaml"), ["stop.env_steps=1e6", "tp.coeff=0.75"])
    assert study.stop.env_steps == 1_000_000.0
    assert study.tp["coeff"] == 0.75
    assert study.stop.as_tune_stop() == {"env_runners/num_env_steps_sampled_lifetime": 1e6, "time_total_s": 150.0}
