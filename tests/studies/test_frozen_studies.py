"""A frozen comparison study runs its check's setting: only the arms, the seeds and the named keys differ.

The checks (`*_check.yaml`) choose a setting on the baseline with tuning seeds; the comparison
file is frozen with that setting copied. A later edit to one file and not the other would make
the comparison run a setting nobody checked; these tests catch it.
"""

from pathlib import Path

import pytest

from rl_tp.study.load import load_study_file

CONFIGS = Path(__file__).resolve().parents[2] / "tune_configs"

# (check, comparison, the keys allowed to differ besides name, tp.coeff and seed, and why)
FROZEN = [
    ("minatar_games_check.yaml", "minatar_games.yaml", {}),
    (
        "minatar_games_ppo_check.yaml",
        "minatar_games_ppo.yaml",
        # Where the sampling runs, not how: PPO's iteration waits for its sample either way
        # (benchmarks/RESULTS.md session 12: 1.14x as fast in the trial's own process).
        {
            "resources.env_runners": (1, 0),
            "resources.cpus_per_env_runner": (0.5, 0.0),
            "resources.cpus_for_main_process": (0.5, 1.0),
        },
    ),
    # The check did not pass at the authors' lr; 3e-4 was chosen on its baseline and tuning seed 100
    # (benchmarks/RESULTS.md session 20), the one change the issue allows (K, workers or lr).
    ("bipedalwalker_check.yaml", "bipedalwalker_eval.yaml", {"rllib.training.lr": (1e-4, 3e-4)}),
]


def flat(settings: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in settings.items():
        if isinstance(value, dict) and "grid_search" not in value:
            out.update(flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


@pytest.mark.parametrize("check, comparison, allowed", FROZEN, ids=[c for _, c, _ in FROZEN])
def test_the_comparison_runs_the_checks_setting(check, comparison, allowed):
    checked = load_study_file(str(CONFIGS / check), [])
    frozen = load_study_file(str(CONFIGS / comparison), [])
    assert checked.tp["coeff"] == 0.0 and frozen.tp["coeff"] == {"grid_search": [0.0, 0.5]}
    assert not set(checked.seeds) & set(frozen.seeds), "evaluation seeds must be fresh"
    a, b = flat(checked.settings_space()), flat(frozen.settings_space())
    differing = {key: (a.get(key), b.get(key)) for key in a.keys() | b.keys() if a.get(key) != b.get(key)}
    assert differing.pop("tp.coeff") and differing.pop("seed")
    assert differing == allowed
    for outside_the_trial in ("stop", "checkpoint", "max_failures"):  # Study keys a trial's settings do not hold.
        assert getattr(checked, outside_the_trial) == getattr(frozen, outside_the_trial)
