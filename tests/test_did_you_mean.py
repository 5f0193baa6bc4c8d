"""One "did you mean": every unknown-key and unknown-value message suggests through `rl_tp.validation.did_you_mean`.

The messages themselves (study file, `--set`, `env.config`, the environment id) are pinned by
tests/studies/test_bad_input.py, tests/studies/test_search.py and tests/studies/test_env_config_dry_run.py,
the environment id's here.
"""

from pathlib import Path

import pytest

from rl_tp.study.errors import StudyError
from rl_tp.study.load import load_study_file
from rl_tp.validation import did_you_mean

REPO = Path(__file__).resolve().parents[1]
RL_TP = REPO / "rl_tp"


def test_the_closest_choice_is_suggested_quoted():
    assert did_you_mean("coef", ["clip", "coeff", "estimator"]) == " (did you mean 'coeff'?)"
    assert did_you_mean(3, ["3x", "window"]) == " (did you mean '3x'?)"  # YAML may give a key that is no string


def test_nothing_close_suggests_nothing():
    assert did_you_mean("zzz", ["clip", "coeff"]) == ""
    assert did_you_mean("coef", []) == ""


def test_several_matches_best_first_and_unquoted_for_environment_ids():
    ids = {"CartPole-v0": None, "CartPole-v1": None, "Acrobot-v1": None}  # a registry is a mapping
    assert did_you_mean("CartPole-v2", ids, n=3, quoted=False) == " (did you mean CartPole-v1, CartPole-v0?)"


def test_no_other_module_calls_difflib():
    callers = sorted(str(p.relative_to(RL_TP)) for p in RL_TP.rglob("*.py") if "get_close_matches" in p.read_text())
    assert callers == ["validation.py"], callers


def test_an_unknown_environment_id_lists_the_three_closest_unquoted():
    with pytest.raises(StudyError) as error:
        load_study_file(str(REPO / "tune_configs" / "quickstart.yaml"), ["env.id=CartPole-v2"])
    assert "environment 'CartPole-v2' is not registered with gymnasium (did you mean CartPole-v1, CartPole-v0, " in (
        error.value.one_line()
    )
