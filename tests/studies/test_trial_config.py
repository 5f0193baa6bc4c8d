"""One trial's settings -> the RLlib config and the resources Tune reserves for it."""

from pathlib import Path

import pytest

from rl_tp.recording.episodes import EpisodeRecorder
from rl_tp.study.build import build_algorithm_config, study_trainable
from rl_tp.study.load import load_study_file
from rl_tp.study.trials import expand_trials
from rl_tp.tp.callbacks import TerminalPredictionCallback

CONFIGS = Path(__file__).resolve().parents[2] / "tune_configs"


def trial_settings(name, *overrides):
    study = load_study_file(str(CONFIGS / name), list(overrides))
    return study, [settings for _, settings in expand_trials(study)]


def test_trial_settings_become_the_rllib_config():
    _, trials = trial_settings(
        "quickstart.yaml",
        "algorithm=PPO",
        "rllib={training: {lr: 0.002}}",
        "resources.env_runners=2",
        "resources.cpus_per_trial=3",
        "resources.envs_per_env_runner=4",
    )
    config = build_algorithm_config(trials[3])
    assert (trials[3]["tp"]["coeff"], trials[3]["seed"]) == (0.5, 1)
    assert config.seed == 1
    assert config.env == "CartPole-v1" and config.lr == 0.002
    assert (config.num_env_runners, config.num_envs_per_env_runner) == (2, 4)
    assert (config.num_cpus_for_main_process, config.num_cpus_per_env_runner) == (1.0, 1.0)
    assert config.restart_failed_env_runners is True
    assert config.learner_config_dict["tp_coeff"] == 0.5
    assert config.learner_config_dict["tp_estimator"] == "mean" and config.learner_config_dict["tp_window"] == 100
    assert EpisodeRecorder in config.callbacks_class and TerminalPredictionCallback in config.callbacks_class


def test_baseline_arm_has_tp_coeff_zero():
    _, trials = trial_settings("quickstart.yaml")
    assert build_algorithm_config(trials[0]).learner_config_dict["tp_coeff"] == 0.0


@pytest.mark.parametrize(
    "env_runners, cpus_per_trial, bundles",
    [(2, 3, [{"CPU": 1.0}, {"CPU": 1.0}, {"CPU": 1.0}]), (1, 1, [{"CPU": 0.5}, {"CPU": 0.5}]), (0, 2, [{"CPU": 2.0}])],
)
def test_tune_reserves_cpus_per_trial(env_runners, cpus_per_trial, bundles):
    study, trials = trial_settings(
        "quickstart.yaml",
        "algorithm=PPO",
        "rllib={}",
        f"resources.env_runners={env_runners}",
        f"resources.cpus_per_trial={cpus_per_trial}",
    )
    request = study_trainable("PPO").default_resource_request(trials[0])
    assert request.bundles == bundles
    assert sum(b["CPU"] for b in request.bundles) == cpus_per_trial


def test_network_preset_is_applied():
    from rl_tp.models.bipedal import PaperBipedalCatalog

    _, trials = trial_settings("bipedalwalker.yaml")
    config = build_algorithm_config(trials[0])
    assert config.get_rl_module_spec().catalog_class is PaperBipedalCatalog


def test_trainable_is_named_after_the_algorithm():
    assert study_trainable("A3C").__name__ == "A3C"
    assert study_trainable("IMPALA").__name__ == "IMPALA"


@pytest.mark.parametrize(
    "name, overrides, cpus",
    [
        ("atari.yaml", [], 9.0),  # 8 workers + the main process, as the file's header says
        ("impala_atari.yaml", [], 10.0),  # + IMPALA's learner process
        ("pommerman_static.yaml", [], 25.0),
        ("bipedalwalker.yaml", [], 9.0),
        (
            "impala_atari.yaml",
            ["seeds=[0]", "resources.env_runners=1", "resources.cpus_per_trial=2", "rllib.learners.num_learners=0"],
            2.0,
        ),
    ],
)
def test_cpus_a_trial_reserves_match_the_config_comments(name, overrides, cpus):
    from rl_tp.cli.runner import check_trials

    study = load_study_file(str(CONFIGS / name), overrides)
    assert check_trials(study)[1] == cpus
