"""`benchmarks/study_speed.py`: one study trial as written and as a variant, a row each; bad input, one line."""

import subprocess
import sys

import pytest

from tests.benchmark_runs import BENCHMARKS, run_quick
from tests.timescale import scaled


def test_quick_measures_the_study_as_written_and_the_variant_with_ratios_to_the_first(tmp_path):
    out, records = run_quick("study_speed.py", "--profile", str(tmp_path), timeout=900)
    written, variant = records
    assert [r["config"]["variant"] for r in records] == ["as written", "resources.envs_per_env_runner=2"]
    assert written["config"]["algorithm"] == "A3C" and written["config"]["env"]["id"] == "CartPole-v1"
    # --quick's own --set reaches both variants; the variant adds its assignment on top.
    assert written["config"]["set"] == ["rllib.reporting.min_time_s_per_iteration=1"]
    assert variant["config"]["set"] == written["config"]["set"] + ["resources.envs_per_env_runner=2"]
    for record in records:
        figures = record["figures"]
        assert figures["env_steps_per_s"] > 0 and figures["seconds_per_iteration"] >= 1.0  # min_time_s 1
        assert figures["driver_peak_rss_mb"] > 0
        # quickstart.yaml stops at 5e4 env steps: the projected minutes follow from the rate.
        assert figures["minutes_per_trial_alone"] == pytest.approx(5e4 / figures["env_steps_per_s"] / 60)
    assert written["figures"]["ratio_to_as_written"] == 1.0
    ratio = variant["figures"]["env_steps_per_s"] / written["figures"]["env_steps_per_s"]
    assert variant["figures"]["ratio_to_as_written"] == pytest.approx(ratio)
    assert "resources.envs_per_env_runner=2" in out
    # --profile: more iterations of each variant under cProfile, its statistics saved and the top printed.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["as_written.prof", "resources.envs_per_env_runner=2.prof"]
    assert out.count("profile of ") == 2 and "cumulative" in out and "algorithm.py" in out


@pytest.mark.parametrize(
    "args, message",
    [
        (["--trial", "5"], "quickstart.yaml has trials 1 to 4 (see --dry-run)"),
        (["--trial", "0"], "quickstart.yaml has trials 1 to 4 (see --dry-run)"),
        (["--compare", "tp.cof=1"], "--set tp.cof: unknown key (did you mean 'tp.coeff'?)"),
    ],
)
def test_a_trial_or_key_the_study_does_not_have_is_one_line_and_a_non_zero_exit(args, message):
    study = str(BENCHMARKS.parent / "tune_configs" / "quickstart.yaml")
    run = subprocess.run(
        [sys.executable, str(BENCHMARKS / "study_speed.py"), "--study", study, *args],
        capture_output=True,
        text=True,
        timeout=scaled(120),
    )
    assert run.returncode != 0 and message in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and "Traceback" not in run.stderr
