"""Learning efficiency: A3C vs A3C-TP over seeds on small episodic tasks that train in minutes.

For each task it writes a study file, runs it with the project's own runner
(`python -m rl_tp.tune`), reads it back with the analysis library and prints,
per task and TP coefficient, env steps to a return threshold and the area
under the learning curve, each as mean over seeds with a 95% bootstrap
interval, plus the TP-vs-baseline difference, its interval and a Welch p-value.
It is not part of CI (it takes tens of minutes); `--quick` (CartPole, 2 seeds,
a few thousand steps) is, to check the output.

    python benchmarks/learning.py [--seeds 5] [--storage-path DIR]

`--study FILE` instead runs one frozen study file as it is (the Mini Pommerman
evidence: `--study tune_configs/pommerman_static_6x6.yaml`; `--resume`
continues an interrupted run, `--analyse-only` re-reads its folder, `--name`
names a study folder run under another name, as `rl-tp tune --name`) and
reports it: a game with a winner (Mini Pommerman) by win rate
(`rl_tp.analysis.outcomes`), any other env by episode return
(`rl_tp.analysis.summary`; `--threshold` is the return whose first crossing is
reported). `--window`, `--threshold` and `--target` default to the study
file's `report:` keys (`window`, `threshold`, `win_rate_target`) as the run
recorded them in every trial's `params.json`, which `rl-tp analyze` reads too:
with them, both tools give the same steps to the same threshold. Per arm a
JSON line, and per seed the curve, final figure, AUC,
env steps to the target and, for TP seeds, the TP head's calibration on its
final checkpoint (`--calibration-episodes` sampled games) in
`benchmarks/results/learning_<study>.json`.

A study whose trials differ by a setting besides lambda_TP and the seed (the
game of tune_configs/minatar_games.yaml) is reported per setting and over the
settings: per setting and arm the figures above (with P(improvement)'s 95%
interval and the TP head's calibration over the arm's seeds), then rliable's
IQM of normalised final returns per arm with its 95% stratified-bootstrap
interval and TP's probability of improvement averaged over the settings. The
normaliser is per setting: 0 = random play (`--random-scores FILE`, the JSONL
of benchmarks/minatar_random.py), else a return of 0; 1 = the baseline's mean
final return. The JSON adds `setting` and `label` to every arm and seed, a
`settings` table and an `aggregate` section; `--figure PATH` (default
`learning_<study>.png` beside the JSON) gets one panel of learning curves per
setting, side by side.

Only finished trials are scored (Tune's `done` on a trial's last result): a
study read while it runs, or after an interruption, leaves out each unfinished
trial with a note on stderr and in the JSON's `notes` (with whatever else could
not be read), so a table read mid-study compares final results only.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yaml
from benchlib import emit, versions

from rl_tp.analysis import outcomes, stats
from rl_tp.analysis.calibration import calibrate, fraction_and_prediction
from rl_tp.analysis.curves import smoothed
from rl_tp.analysis.rollout import play, restore
from rl_tp.analysis.study import finished_only, load_results
from rl_tp.analysis.summary import summarize, trial_scores


class Task(NamedTuple):
    """A small episodic task: what to train on, with which network, and what counts as learned."""

    env_id: str
    env_config: dict
    network: str
    threshold: float  # return the smoothed learning curve must reach
    env_steps: int  # per trial


TASKS = {
    "cartpole": Task("CartPole-v1", {}, "default", 100.0, 60_000),
    "acrobot": Task("Acrobot-v1", {}, "default", -150.0, 60_000),
    "pommerman_6x6_static": Task(
        "rl_tp/MiniPommerman-v0",
        {"opponent": "static", "board_size": 6, "num_rigid": 4, "num_wood": 4, "num_items": 2},
        "paper_pommerman",  # RLlib has no default CNN for 22 x 6 x 6 feature planes.
        0.5,
        60_000,
    ),
}
WINDOW = 20
LEARNING_RATE = 1e-3  # The paper's 1e-4 is tuned for Atari-length runs.
REPO = Path(__file__).resolve().parents[1]
RESULTS_DIR = REPO / "benchmarks" / "results"
WIN_RATE_WINDOW = 500
"""Games in the win-rate moving average (the paper's 5,000 is for runs of millions of games)."""
TARGET_WIN_RATE = 0.6
RETURN_WINDOW = 100
"""Episodes in the return moving average of a study reported by return."""
CURVE_POINTS = 100
AGGREGATE_RESAMPLES = 2000
"""rliable's bootstrap resamples for the aggregate over settings (rl_tp.analysis.aggregate's default)."""
CALIBRATION_EPISODES = 50
"""Games each TP seed's final checkpoint plays (sampled actions, as in training) to calibrate its TP head."""
CALIBRATION_FILE = "tp_calibration.json"
"""A trial folder's stored calibration (`benchmarks/study_archive.py` writes it), read in place of a checkpoint."""


def study_file(name: str, task: Task, seeds: int, env_steps: int, directory: Path) -> Path:
    study = {
        "name": name,
        "algorithm": "A3C",
        "env": {"id": task.env_id, "config": task.env_config} if task.env_config else {"id": task.env_id},
        "network": task.network,
        "tp": {"coeff": {"grid_search": [0.0, 0.5]}},
        "seeds": list(range(seeds)),
        "stop": {"env_steps": env_steps},
        "resources": {"env_runners": 1, "cpus_per_trial": 1},
        "checkpoint": {"frequency": 0, "keep": 1},
        "rllib": {"training": {"lr": LEARNING_RATE}, "reporting": {"min_time_s_per_iteration": 2}},
        "report": {"threshold": task.threshold, "window": WINDOW},  # So `rl-tp analyze` scores it alike.
    }
    path = directory / f"{name}.yaml"
    path.write_text(yaml.safe_dump(study))
    return path


def _fmt(value, pattern: str) -> str:
    return "-" if value is None else pattern.format(value)


def _number(value) -> float | None:
    """`value` as a float, or None where it is missing or not finite (JSON has no NaN)."""
    return float(value) if value is not None and math.isfinite(float(value)) else None


def _curve(trial_episodes, window: int, column: str):
    """The trial's moving average of `column` from its first full window, and that curve thinned to ~CURVE_POINTS."""
    curve = smoothed(trial_episodes, window, column).iloc[window - 1 :]
    return curve, curve.iloc[:: max(1, len(curve) // CURVE_POINTS)]


def _seed_record(trial_games, score: dict, window: int, target: float) -> dict:
    """One seed's figures and its win-rate curve, thinned to about CURVE_POINTS points."""
    curve, points = _curve(trial_games, window, outcomes.WIN)
    steps = outcomes.steps_column(target)
    return {
        "tp_coeff": float(score["tp_coeff"]), "seed": int(score["seed"]), "games": int(score["games"]),
        "final_win_rate": _number(score["final_win_rate"]), "final_loss_rate": _number(score["final_loss_rate"]),
        "final_tie_rate": _number(score["final_tie_rate"]), "win_rate_auc": _number(score["win_rate_auc"]),
        steps: _number(score[steps]),
        "max_win_rate": _number(curve["smoothed"].max()) if len(curve) else None,
        "curve": {"env_steps": points["env_steps"].tolist(), "episode": points["episode"].tolist(),
                  "win_rate": [round(float(v), 4) for v in points["smoothed"]]},
    }  # fmt: skip


def tp_head_calibration(checkpoint: Path, episodes: int, seed: int = 0) -> dict:
    """How the TP head of `checkpoint` tracks the true fraction of the episode elapsed, over `episodes` games.

    The games use sampled actions, the policy as it trained. `corr_with_fraction_elapsed` is the
    Pearson correlation over all steps: 0 for a head that predicts one value whatever the state.
    """
    rollouts = play(restore(checkpoint), episodes, explore=True, seed=seed)
    calibration = calibrate(rollouts)
    fraction, prediction = fraction_and_prediction(rollouts)
    spread = float(prediction.std())
    return {
        "checkpoint": checkpoint.name,
        "episodes": episodes,
        "steps": int(prediction.size),
        "mean_episode_length": float(np.mean([r.length for r in rollouts])),
        "prediction_mean": float(prediction.mean()),
        "prediction_std": spread,
        "corr_with_fraction_elapsed": float(np.corrcoef(fraction, prediction)[0, 1]) if spread > 0 else 0.0,
        "bins": {
            "fraction_elapsed": [round(float(v), 3) for v in calibration.fraction],
            "predicted_mean": [None if np.isnan(v) else round(float(v), 4) for v in calibration.predicted],
            "steps": [int(v) for v in calibration.counts],
        },
    }


def frozen_study(args: argparse.Namespace) -> None:
    """Run (or resume, or only re-read) a frozen study file and report it by win rate or by return."""
    study_file = args.study.resolve()
    name = args.name or yaml.safe_load(study_file.read_text()).get("name") or study_file.stem
    storage = (args.storage_path or REPO / "results").resolve()
    if not args.analyse_only:
        command = [sys.executable, "-m", "rl_tp.tune", str(study_file), "--storage-path", str(storage)]
        command += ["--name", args.name] if args.name else []
        if subprocess.run(command + (["--resume"] if args.resume else [])).returncode != 0:
            sys.exit(f"learning.py: the study {study_file} did not finish; continue it with --resume")
    study = finished_only(load_results(storage / name))
    if study.trials.empty:
        sys.exit(f"learning.py: {storage / name} has no finished trial to report yet; continue it with --resume")
    if study.episodes.empty:
        sys.exit(f"learning.py: {storage / name} has no episodes to report")
    for problem in study.problems:
        print(f"learning.py: note: {problem}", file=sys.stderr)
    if not outcomes.games(study.episodes).empty:
        return win_rate_report(study, name, study_file, args)
    return return_report(study, name, study_file, args)


def _study_path(study_file: Path) -> str:
    return str(study_file.relative_to(REPO)) if study_file.is_relative_to(REPO) else str(study_file)


def _calibration(study, trial: str, tp_coeff: float, episodes: int) -> dict | None:
    """The TP head's calibration on the trial's final checkpoint (None for a baseline, or none asked).

    A trial carried by `benchmarks/study_archive.py` has no checkpoint but the calibration computed on it
    before it was archived (`CALIBRATION_FILE`, with its own number of games), which is read instead.
    """
    if tp_coeff == 0 or episodes <= 0:
        return None
    stored = Path(study.path) / trial / CALIBRATION_FILE
    if stored.exists():
        return json.loads(stored.read_text())
    checkpoint = study.trials.loc[study.trials["trial"] == trial, "checkpoint"].iloc[0]
    return None if checkpoint is None else tp_head_calibration(Path(checkpoint), episodes)


def _return_seed(study, score, window: int, args: argparse.Namespace) -> dict:
    """One seed's figures and its return curve, thinned to about CURVE_POINTS points (and its TP head's calibration)."""
    episodes = study.episodes[study.episodes["trial"] == score["trial"]]
    curve, points = _curve(episodes, window, "episode_return")
    record = {
        "tp_coeff": float(score["tp_coeff"]), "seed": int(score["seed"]), "episodes": int(score["episodes"]),
        "final_return": _number(score["final_return"]), "auc": _number(score["auc"]),
        "threshold": float(score["threshold"]), "steps_to_threshold": _number(score["steps_to_threshold"]),
        "max_return": _number(curve["smoothed"].max()) if len(curve) else None,
        "curve": {"env_steps": points["env_steps"].tolist(), "episode": points["episode"].tolist(),
                  "return": [round(float(v), 3) for v in points["smoothed"]]},
    }  # fmt: skip
    calibration = _calibration(study, score["trial"], record["tp_coeff"], args.calibration_episodes)
    if calibration is not None:
        record["tp_calibration"] = calibration
    return record


def _return_figures(row, mine: list[dict], baseline: list[dict]) -> dict:
    """An arm's summary figures (final return, AUC, steps to threshold); for TP, P(improvement) over the baseline."""
    figures = {key: _number(row[key]) for key in row.index if key.startswith(("final_return", "auc", "steps_to"))}
    if row["tp_coeff"] != 0:
        for metric in ("final_return", "auc"):
            figures[f"{metric}_p_improvement"] = stats.probability_of_improvement(
                [s[metric] for s in mine], [s[metric] for s in baseline]
            )
    return figures


def return_report(study, name: str, study_file: Path, args: argparse.Namespace) -> None:
    """Report a study by episode return: per arm the summary's figures, per seed its return curve.

    A study of several settings (games) is reported per setting and over all of them: `settings_report`.
    """
    window = args.window or study.reporting.window or RETURN_WINDOW
    scores = trial_scores(study, window, threshold=args.threshold)  # None: the study file's report.threshold.
    if scores["setting"].nunique() > 1:
        return settings_report(study, scores, name, study_file, window, args)
    if args.random_scores is not None:
        print("learning.py: note: --random-scores is used only by a study of several settings", file=sys.stderr)
    package_versions = versions(["ray", "torch"])
    seeds = [_return_seed(study, score, window, args) for _, score in scores.iterrows()]
    baseline = [s for s in seeds if s["tp_coeff"] == 0]
    arms = []
    for _, row in summarize(scores).iterrows():
        mine = [s for s in seeds if s["tp_coeff"] == float(row["tp_coeff"])]
        config = {
            "study": name, "study_file": _study_path(study_file), "tp_coeff": float(row["tp_coeff"]),
            "seeds": len(mine), "window_episodes": window, "threshold": float(row["threshold"]),
            "reached_threshold": row["reached_threshold"], "verdict": row["verdict"],
        }  # fmt: skip
        arms.append(emit("learning_return", config, _return_figures(row, mine, baseline), package_versions))
    out = _write_results(
        args,
        name,
        {
            "study": name,
            "code": _trials_code(study),
            "notes": study.problems,
            "window_episodes": window,
            "arms": arms,
            "seeds": seeds,
        },
    )
    print(f"\n{'tp':>4} {'seed':>4} {'episodes':>8} {'final return':>12} {'max return':>10} {'steps to thr.':>13} "
          f"{'AUC':>8} {'TP head: mean, std, corr(fraction elapsed)':>44}")  # fmt: skip
    for s in seeds:
        print(
            f"{s['tp_coeff']:>4} {s['seed']:>4} {s['episodes']:>8} {s['final_return']:>12.2f} "
            f"{s['max_return'] or 0:>10.2f} {_fmt(s['steps_to_threshold'], '{:,.0f}'):>13} {s['auc']:>8.2f} "
            f"{_calibration_text(s.get('tp_calibration'))}"
        )
    print(f"per-seed curves and figures: {out}")


def setting_labels(settings: list[str]) -> dict[str, str]:
    """Each setting's short name: the words that tell it from the others (`config.game=breakout`), the value
    alone (`breakout`) when one key is all that differs."""
    words = [setting.split(" ") for setting in settings]
    shared = set.intersection(*(set(w) for w in words))
    differing = {setting: [w for w in ws if w not in shared] for setting, ws in zip(settings, words, strict=True)}
    keys = {w.split("=", 1)[0] for ws in differing.values() for w in ws if "=" in w}
    single_key = len(keys) == 1 and all(len(ws) == 1 and "=" in ws[0] for ws in differing.values())
    return {
        setting: (ws[0].split("=", 1)[1] if single_key else " ".join(ws) or setting)
        for setting, ws in differing.items()
    }


def read_random_scores(path: Path) -> list[dict]:
    """The random-play rows of a JSONL file that benchmarks/minatar_random.py wrote (its other lines are skipped)."""
    try:
        lines = path.read_text().splitlines()
    except OSError as error:
        sys.exit(f"learning.py: --random-scores {path}: cannot be read ({error.strerror})")
    rows = [json.loads(line) for line in lines if line.startswith("{")]
    rows = [r for r in rows if "env_id" in r.get("config", {}) and "return_mean" in r.get("figures", {})]
    if not rows:
        sys.exit(f"learning.py: --random-scores {path}: no random-play row (benchmarks/minatar_random.py writes them)")
    return rows


def random_returns(environments: dict[str, str], rows: list[dict], path: Path) -> dict[str, float]:
    """Per setting, the mean return of random play on its environment (`rl_tp/MinAtar-v0 config.game=breakout`).

    A row matches when its env id is the setting's and its env config has every `key=value` the
    setting's environment names; each setting needs exactly one.
    """
    found = {}
    for setting, environment in environments.items():
        env_id, *pairs = environment.split(" ")
        wanted = dict(pair.removeprefix("config.").split("=", 1) for pair in pairs if "=" in pair)
        matches = [
            row
            for row in rows
            if row["config"]["env_id"] == env_id
            and all(str(row["config"].get("env_config", {}).get(k)) == v for k, v in wanted.items())
        ]
        if len(matches) != 1:
            problem = "no row" if not matches else f"{len(matches)} rows"
            sys.exit(f"learning.py: --random-scores {path}: {problem} for {environment}; one row per setting is needed")
        found[setting] = float(matches[0]["figures"]["return_mean"])
    return found


NORMALISATIONS = {
    "random_to_baseline": "(final return - random play's mean return) / (the baseline's mean final return - random "
    "play's), per setting: 0 = random play, 1 = the baseline's mean",
    "baseline": "final return / the baseline's mean final return, per setting: 0 = a return of 0, 1 = the baseline's "
    "mean (no --random-scores given)",
}


def aggregate_report(scores, labels: dict[str, str], random: dict[str, float] | None, args) -> dict:
    """Over the settings: rliable's IQM of normalised final returns per arm, and TP's probability of improvement.

    Normalised per setting by random play (zero) and the baseline's mean final return (one), or by the
    baseline's mean alone without random scores. The probability of improvement is scale-free, so it is
    computed on the raw scores of every setting both arms have; the IQM only where the scale exists.
    """
    from rl_tp.analysis import aggregate
    from rl_tp.analysis.figures import coefficient_label

    settings = sorted(scores["setting"].unique())
    baseline = scores[scores["tp_coeff"] == 0].groupby("setting")["final_return"].mean().to_dict()
    zero = random if random is not None else dict.fromkeys(settings, 0.0)
    excluded = []
    for setting in settings:
        if setting not in baseline or not math.isfinite(baseline[setting]):
            excluded.append({"setting": setting, "label": labels[setting], "reason": "no baseline (tp coeff 0) here"})
        elif baseline[setting] <= zero[setting]:
            excluded.append({"setting": setting, "label": labels[setting],
                             "reason": f"the baseline's mean final return {baseline[setting]:.4g} is not above the "
                                       f"zero of the scale {zero[setting]:.4g}: no scale to normalise by"})  # fmt: skip
    frame = aggregate.reference_normalised_scores(scores, zero, baseline)
    matrices, normalised_settings = aggregate.task_matrices(frame, "normalised")
    iqm = aggregate.iqm_estimates(matrices, args.aggregate_resamples, seed=0)
    algorithms = sorted(scores["algorithm"].unique())
    tp_coeffs = sorted(c for c in scores["tp_coeff"].unique() if c != 0)
    arms = []
    for coeff in sorted(scores["tp_coeff"].unique()):
        point, low, high = iqm.get(coeff, (None, None, None))
        figures = {
            "iqm_normalised_final_return": _number(point),
            "iqm_normalised_final_return_ci_low": _number(low),
            "iqm_normalised_final_return_ci_high": _number(high),
        }
        compared = []
        if coeff != 0:
            for metric in ("final_return", "auc"):
                pair, compared = aggregate.task_matrices(scores[scores["tp_coeff"].isin([0.0, coeff])], metric)
                estimate = (
                    aggregate.probability_of_improvement_estimate(pair[coeff], pair[0.0], args.aggregate_resamples)
                    if compared and len(pair) == 2
                    else (None, None, None)
                )
                for suffix, value in zip(("", "_ci_low", "_ci_high"), estimate, strict=True):
                    figures[f"{metric}_p_improvement{suffix}"] = _number(value)
        arms.append({
            "tp_coeff": float(coeff),
            "arm": "/".join(coefficient_label(a, coeff, tp_coeffs) for a in algorithms),
            "runs_per_setting": int(matrices[coeff].shape[0]) if coeff in matrices else 0,
            "iqm_settings": [labels[s] for s in normalised_settings],
            **({"p_improvement_settings": [labels[s] for s in compared]} if coeff != 0 else {}),
            "figures": figures,
        })  # fmt: skip
    method = "random_to_baseline" if random is not None else "baseline"
    return {
        "normalisation": {
            "method": method,
            "formula": NORMALISATIONS[method],
            "random_scores": str(args.random_scores) if args.random_scores is not None else None,
            "per_setting": {labels[s]: {"zero": zero[s], "one": _number(baseline.get(s))} for s in settings},
        },
        "excluded": excluded,
        "resamples": args.aggregate_resamples,
        "confidence": stats.CONFIDENCE,
        "note": "IQM: rliable's interquartile mean over all runs and settings, 95% stratified-bootstrap interval "
        "(runs resampled within each setting); each arm cut to its smallest seed count over the settings. "
        "P(improvement): per setting the chance that a TP seed beats a baseline seed (ties half), averaged "
        "over the settings (rliable's probability_of_improvement), arms resampled independently.",
        "arms": arms,
    }


def _head_figures(mine: list[dict]) -> dict:
    """The TP head's calibration over an arm's seeds that were rolled out (empty when none was)."""
    heads = [s["tp_calibration"] for s in mine if s.get("tp_calibration")]
    if not heads:
        return {}
    return {
        "tp_head_seeds": len(heads),
        "tp_head_corr_with_fraction_elapsed_mean": float(np.mean([h["corr_with_fraction_elapsed"] for h in heads])),
        "tp_head_prediction_mean": float(np.mean([h["prediction_mean"] for h in heads])),
        "tp_head_prediction_std_mean": float(np.mean([h["prediction_std"] for h in heads])),
    }


def settings_report(study, scores, name: str, study_file: Path, window: int, args: argparse.Namespace) -> None:
    """Report a study whose trials differ by a setting (the game): per setting and arm, and over the settings.

    Per setting (game) and arm the return report's figures, with the interval of TP's P(improvement)
    and the TP head's calibration; over the settings `aggregate_report`; one figure with a panel per
    setting; the JSON adds `setting` and `label` to every arm and seed, `settings` and `aggregate`.
    """
    from rl_tp.analysis.figures import save, settings_side_by_side_figure

    package_versions = versions(["ray", "torch"])
    settings = sorted(scores["setting"].unique())
    labels = setting_labels(settings)
    environments = scores.groupby("setting")["environment"].first().to_dict()
    random = None
    if args.random_scores is not None:
        random = random_returns(environments, read_random_scores(args.random_scores), args.random_scores)
    seeds = [
        {"setting": score["setting"], "label": labels[score["setting"]], **_return_seed(study, score, window, args)}
        for _, score in scores.iterrows()
    ]
    rng = np.random.default_rng(0)
    tables = {
        setting: {
            "setting": setting,
            "label": labels[setting],
            "environment": environments[setting],
            "random_return": None if random is None else random[setting],
            "arms": [],
        }
        for setting in settings
    }
    arms = []
    for _, row in summarize(scores).iterrows():
        setting, coeff = row["setting"], float(row["tp_coeff"])
        baseline = [s for s in seeds if s["setting"] == setting and s["tp_coeff"] == 0]
        mine = [s for s in seeds if s["setting"] == setting and s["tp_coeff"] == coeff]
        figures = _return_figures(row, mine, baseline)
        if coeff != 0:
            for metric in ("final_return", "auc"):
                low, high = stats.two_sample_interval(
                    stats.pairwise_improvement, [s[metric] for s in mine], [s[metric] for s in baseline], rng=rng
                )
                figures[f"{metric}_p_improvement_ci_low"], figures[f"{metric}_p_improvement_ci_high"] = (
                    _number(low), _number(high),
                )  # fmt: skip
        figures.update(_head_figures(mine))
        config = {
            "study": name, "study_file": _study_path(study_file), "setting": setting, "label": labels[setting],
            "tp_coeff": coeff, "seeds": len(mine), "window_episodes": window, "threshold": float(row["threshold"]),
            "reached_threshold": row["reached_threshold"], "verdict": row["verdict"],
        }  # fmt: skip
        arms.append(emit("learning_return", config, figures, package_versions))
        tables[setting]["arms"].append(
            {key: config[key] for key in ("tp_coeff", "seeds", "threshold", "reached_threshold", "verdict")}
            | {"figures": figures}
        )
    overall = aggregate_report(scores, labels, random, args)
    for arm in overall["arms"]:
        config = {
            "study": name, "study_file": _study_path(study_file), "tp_coeff": arm["tp_coeff"], "arm": arm["arm"],
            "runs_per_setting": arm["runs_per_setting"], "normalisation": overall["normalisation"]["method"],
            "settings": arm["iqm_settings"],
        }  # fmt: skip
        emit("learning_return_aggregate", config, arm["figures"], package_versions)
    figure = save(settings_side_by_side_figure(study, window, labels), args.figure or _figure_path(args, name))
    out = _write_results(
        args,
        name,
        {
            "study": name,
            "code": _trials_code(study),
            "notes": study.problems,
            "window_episodes": window,
            "figure": str(figure),
            "settings": list(tables.values()),
            "aggregate": overall,
            "arms": arms,
            "seeds": seeds,
        },
    )
    print(settings_table(tables, overall, study))
    print(f"per-seed curves and figures: {out}\nper-setting curves: {figure}")


def _figure_path(args: argparse.Namespace, name: str) -> Path:
    return args.results_dir / f"learning_{name}.png"


def settings_table(tables: dict[str, dict], overall: dict, study) -> str:
    """One row per setting and arm, then one per arm over the settings."""
    algorithms = study.trials.groupby("setting")["algorithm"].first().to_dict()

    def interval(f: dict, key: str, digits: str = ".2f") -> str:
        """`key` with its interval (`<metric>_ci_low` for `<metric>_mean`, else `<key>_ci_low`)."""
        if f.get(key) is None:
            return "-"
        stem = key.removesuffix("_mean")
        low, high = f.get(f"{stem}_ci_low"), f.get(f"{stem}_ci_high")
        bounds = f" [{low:{digits}}, {high:{digits}}]" if low is not None and high is not None else ""
        return f"{f[key]:{digits}}{bounds}"

    lines = [
        f"\n{'setting':<16} {'arm':<10} {'seeds':>5} {'final return [95% CI]':>24} {'Δ vs baseline [95% CI]':>24} "
        f"{'P(TP>base) [95% CI]':>20} {'AUC':>8} {'Δ AUC [95% CI]':>24} {'steps to thr. (reached)':>24} "
        f"{'TP head corr':>12} {'× random':>8}"
    ]
    for setting, table in tables.items():
        tp_coeffs = [a["tp_coeff"] for a in table["arms"] if a["tp_coeff"] != 0]
        for arm in table["arms"]:
            f = arm["figures"]
            label = coefficient_label_text(algorithms[setting], arm["tp_coeff"], tp_coeffs)
            steps = f"{_fmt(f.get('steps_to_threshold_mean'), '{:,.0f}')} ({arm['reached_threshold']})"
            head = _fmt(f.get("tp_head_corr_with_fraction_elapsed_mean"), "{:+.2f}")
            random = table["random_return"]
            mean = f.get("final_return_mean")
            ratio = "-" if not random or mean is None else f"{mean / random:.1f}"
            lines.append(
                f"{table['label']:<16} {label:<10} {arm['seeds']:>5} {interval(f, 'final_return_mean'):>24} "
                f"{interval(f, 'final_return_diff', '+.2f'):>24} {interval(f, 'final_return_p_improvement'):>20} "
                f"{_fmt(f.get('auc_mean'), '{:.2f}'):>8} {interval(f, 'auc_diff', '+.2f'):>24} {steps:>24} "
                f"{head:>12} {ratio:>8}"
            )
    normalisation = overall["normalisation"]
    lines.append(f"aggregate over settings, IQM of normalised final return ({normalisation['formula']}):")
    for arm in overall["arms"]:
        f = arm["figures"]
        improvement = (
            f"  P(TP > baseline) final return {interval(f, 'final_return_p_improvement')}, "
            f"AUC {interval(f, 'auc_p_improvement')}"
            if arm["tp_coeff"] != 0
            else ""
        )
        lines.append(
            f"{'all (' + str(len(arm['iqm_settings'])) + ')':<16} {arm['arm']:<10} {arm['runs_per_setting']:>5} "
            f"IQM {interval(f, 'iqm_normalised_final_return')}{improvement}"
        )
    lines += [f"not normalised: {e['label']}: {e['reason']}" for e in overall["excluded"]]
    return "\n".join(lines)


def coefficient_label_text(algorithm: str, coeff: float, tp_coeffs: list[float]) -> str:
    """`A3C`, `A3C-TP`, or `A3C-TP 0.5` among several TP coefficients (the figures' legend names, shorter)."""
    if coeff == 0:
        return algorithm
    return f"{algorithm}-TP" if len(set(tp_coeffs)) == 1 else f"{algorithm}-TP {coeff:g}"


def _calibration_text(head: dict | None) -> str:
    if not head:
        return ""
    return f"{head['prediction_mean']:>30.2f}, {head['prediction_std']:.3f}, {head['corr_with_fraction_elapsed']:+.2f}"


def _trials_code(study) -> dict:
    """What code ran the trials (the study folder's code.json), so a result says which loss and units made it."""
    if study.code:
        return study.code
    return {"note": f"{study.path} has no code.json (run before rl-tp recorded it): the trials' code is unknown"}


def _write_results(args: argparse.Namespace, name: str, results: dict) -> Path:
    args.results_dir.mkdir(parents=True, exist_ok=True)
    out = args.results_dir / f"learning_{name}.json"
    out.write_text(json.dumps(results, indent=1))
    return out


def win_rate_report(study, name: str, study_file: Path, args: argparse.Namespace) -> None:
    """Report a study of games with a winner by win rate: per arm the outcome summary, per seed its curve."""
    window = args.window or study.reporting.window or WIN_RATE_WINDOW
    target = args.target if args.target is not None else study.reporting.win_rate_target
    target = TARGET_WIN_RATE if target is None else target
    scores = outcomes.trial_outcome_scores(study, window, target)
    package_versions = versions(["ray", "torch"])
    steps, reached = outcomes.steps_column(target), outcomes.reached_column(target)
    metrics = outcomes.win_rate_metrics(outcomes.scored_thresholds(scores))
    seeds = []
    for _, score in scores.iterrows():
        trial_games = outcomes.games(study.episodes[study.episodes["trial"] == score["trial"]]).sort_values("episode")
        record = _seed_record(trial_games, score, window, target)
        calibration = _calibration(study, score["trial"], record["tp_coeff"], args.calibration_episodes)
        if calibration is not None:
            record["tp_calibration"] = calibration
        seeds.append(record)
    arms = []
    for _, row in outcomes.summarize_outcomes(scores).iterrows():
        mine = [s for s in seeds if s["tp_coeff"] == float(row["tp_coeff"])]
        config = {
            "study": name,
            "study_file": _study_path(study_file),
            "tp_coeff": float(row["tp_coeff"]),
            "seeds": len(mine),
            "window_games": window,
            reached: row[reached],
        }
        figures = {
            key: (float(row[key]) if math.isfinite(float(row[key])) else None)
            for key in row.index
            if key.startswith(metrics)
        }
        arms.append(emit("learning_win_rate", config, figures, package_versions))
    out = _write_results(
        args,
        name,
        {
            "study": name,
            "code": _trials_code(study),
            "notes": study.problems,
            "window_games": window,
            "target_win_rate": target,
            "arms": arms,
            "seeds": seeds,
        },
    )
    print(
        f"\n{'tp':>4} {'seed':>4} {'games':>6} {'final win':>9} {'max win':>8} "
        f"{f'steps to {outcomes.percent(target)}%':>14} {'AUC':>6} {'TP head: mean, std, corr(fraction elapsed)':>44}"
    )
    for s in seeds:
        calibration = _calibration_text(s.get("tp_calibration"))
        print(
            f"{s['tp_coeff']:>4} {s['seed']:>4} {s['games']:>6} {s['final_win_rate']:>9.2f} "
            f"{s['max_win_rate'] or 0:>8.2f} "
            f"{_fmt(s[steps], '{:,.0f}'):>14} {s['win_rate_auc']:>6.3f} {calibration}"
        )
    print(f"per-seed curves and figures: {out}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="CartPole, 2 seeds, a few thousand steps")
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument(
        "--storage-path",
        type=Path,
        default=None,
        help="keep the studies here (default: a temp dir; with --study: ./results)",
    )
    parser.add_argument(
        "--study", type=Path, default=None, help="run this frozen study file and report it (win rate or return)"
    )
    parser.add_argument(
        "--name", default=None, help="with --study: the study folder's name, when not the file's (rl-tp tune --name)"
    )
    parser.add_argument("--resume", action="store_true", help="with --study: continue its interrupted run")
    parser.add_argument(
        "--analyse-only",
        action="store_true",
        help="with --study: only re-read its folder (unfinished trials are left out, with a note)",
    )
    parser.add_argument(
        "--window",
        type=int,
        default=None,
        help=f"games (episodes) in the moving average (default: the study file's report.window, else "
        f"{WIN_RATE_WINDOW} for win rate, {RETURN_WINDOW} for return)",
    )
    parser.add_argument(
        "--threshold",
        type=float,
        default=None,
        help="with --study on an env without a winner: the return whose first crossing is reported "
        "(default: the study file's report.threshold, else the baseline's mean final return)",
    )
    parser.add_argument(
        "--target",
        type=float,
        default=None,
        help=f"win rate whose first crossing is reported (default: the study file's report.win_rate_target, "
        f"else {TARGET_WIN_RATE})",
    )
    parser.add_argument(
        "--results-dir", type=Path, default=RESULTS_DIR, help="with --study: where learning_<study>.json goes"
    )
    parser.add_argument(
        "--random-scores",
        type=Path,
        default=None,
        help="with --study over several settings: random play's returns (benchmarks/minatar_random.py's JSONL), the "
        "zero of the normalised scores (default: a return of 0)",
    )
    parser.add_argument(
        "--figure",
        type=Path,
        default=None,
        help="with --study over several settings: where the per-setting curves go (default: "
        "RESULTS_DIR/learning_<study>.png)",
    )
    parser.add_argument(
        "--aggregate-resamples",
        type=int,
        default=AGGREGATE_RESAMPLES,
        help=f"with --study over several settings: rliable's bootstrap resamples (default {AGGREGATE_RESAMPLES})",
    )
    parser.add_argument(
        "--calibration-episodes",
        type=int,
        default=CALIBRATION_EPISODES,
        help=f"with --study: games per TP seed for its TP head's calibration (default {CALIBRATION_EPISODES}; 0 skips)",
    )
    args = parser.parse_args()
    if args.study is not None:
        return frozen_study(args)
    tasks, seeds = (["cartpole"], 2) if args.quick else (args.tasks, args.seeds)
    package_versions = versions(["ray", "torch"])
    storage = args.storage_path or Path(tempfile.mkdtemp(prefix="rl_tp_learning_"))
    stamp = time.strftime("%Y%m%d-%H%M%S")
    rows = []
    for task in tasks:
        env_steps = 4_000 if args.quick else TASKS[task].env_steps
        config_path = study_file(task, TASKS[task], seeds, env_steps, storage)
        name = f"learning-{task}-{stamp}"
        command = [sys.executable, "-m", "rl_tp.tune", str(config_path), "--storage-path", str(storage), "--name", name]
        if subprocess.run(command, stdout=subprocess.DEVNULL).returncode != 0:
            sys.exit(f"learning.py: the {task} study failed; its trials' error.txt files are under {storage / name}")
        study = load_results(storage / name)
        table = summarize(trial_scores(study, WINDOW))  # The threshold: the study file's report.threshold.
        for _, row in table.iterrows():
            figures = {  # Non-finite (e.g. a threshold never reached) is reported as null.
                key: float(row[key]) if math.isfinite(float(row[key])) else None
                for key in (
                    "steps_to_threshold_mean",
                    "steps_to_threshold_ci_low",
                    "steps_to_threshold_ci_high",
                    "auc_mean",
                    "auc_ci_low",
                    "auc_ci_high",
                    "final_return_mean",
                    "auc_diff",
                    "auc_diff_ci_low",
                    "auc_diff_ci_high",
                    "auc_p_value",
                )
            }
            config = {
                "task": task,
                "algorithm": "A3C",
                "tp_coeff": float(row["tp_coeff"]),
                "seeds": int(row["seeds"]),
                "env_steps_per_trial": env_steps,
                "threshold": TASKS[task].threshold,
                "window": WINDOW,
                "reached_threshold": row["reached_threshold"],
                "verdict": row["verdict"],
            }
            rows.append((config, figures))
            emit("learning_efficiency", config, figures, package_versions)
    print()
    print(f"{'task':<22} {'tp':>4} {'seeds':>5} {'reached':>7} {'steps to threshold':>20} {'AUC':>10}  verdict")
    for config, f in rows:
        print(
            f"{config['task']:<22} {config['tp_coeff']:>4} {config['seeds']:>5} {config['reached_threshold']:>7} "
            f"{_fmt(f['steps_to_threshold_mean'], '{:,.0f}'):>20} {_fmt(f['auc_mean'], '{:.1f}'):>10}  "
            f"{config['verdict']}"
        )


if __name__ == "__main__":
    main()
