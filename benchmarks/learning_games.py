"""The report of a study over several settings (MinAtar's games) for `benchmarks/learning.py --study`.

Per setting and arm the return report's figures (`learning_score`), with the interval of TP's
P(improvement) and the TP head's calibration over the arm's seeds; over the settings rliable's
IQM of normalised final returns per arm and TP's probability of improvement
(`rl_tp.analysis.aggregate`); one figure with a panel of learning curves per setting. The
normaliser is per setting: 0 = random play (`--random-scores`, benchmarks/minatar_random.py's
JSONL), else a return of 0; 1 = the baseline's mean final return.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from benchlib import emit, versions
from learning_score import (
    REPO,
    arm_config,
    fmt,
    number,
    return_figures,
    return_seed,
    study_path,
    with_improvement_intervals,
    write_results,
)

from rl_tp.analysis import stats
from rl_tp.analysis.study import Study
from rl_tp.analysis.summary import summarize

BOOTSTRAP_SEED = 0
"""The study's bootstrap seed: each setting's intervals draw from it and the setting's name, the aggregate from it."""
AGGREGATE_RESAMPLES = 2000
"""rliable's bootstrap resamples for the aggregate over settings (rl_tp.analysis.aggregate's default)."""
NORMALISATIONS = {
    "random_to_baseline": "(final return - random play's mean return) / (the baseline's mean final return - random "
    "play's), per setting: 0 = random play, 1 = the baseline's mean",
    "baseline": "final return / the baseline's mean final return, per setting: 0 = a return of 0, 1 = the baseline's "
    "mean (no --random-scores given)",
}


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


def aggregate_report(
    scores: pd.DataFrame, labels: dict[str, str], random: dict[str, float] | None, args: argparse.Namespace
) -> dict:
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
    iqm = aggregate.iqm_estimates(matrices, args.aggregate_resamples, seed=BOOTSTRAP_SEED)
    algorithms = sorted(scores["algorithm"].unique())
    tp_coeffs = sorted(c for c in scores["tp_coeff"].unique() if c != 0)
    arms = []
    for coeff in sorted(scores["tp_coeff"].unique()):
        point, low, high = iqm.get(coeff, (None, None, None))
        figures = {
            "iqm_normalised_final_return": number(point),
            "iqm_normalised_final_return_ci_low": number(low),
            "iqm_normalised_final_return_ci_high": number(high),
        }
        compared = []
        if coeff != 0:
            for metric in ("final_return", "auc"):
                pair, compared = aggregate.task_matrices(scores[scores["tp_coeff"].isin([0.0, coeff])], metric)
                estimate = (
                    aggregate.probability_of_improvement_estimate(
                        pair[coeff], pair[0.0], args.aggregate_resamples, seed=BOOTSTRAP_SEED
                    )
                    if compared and len(pair) == 2
                    else (None, None, None)
                )
                for suffix, value in zip(("", "_ci_low", "_ci_high"), estimate, strict=True):
                    figures[f"{metric}_p_improvement{suffix}"] = number(value)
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
            "per_setting": {labels[s]: {"zero": zero[s], "one": number(baseline.get(s))} for s in settings},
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


def head_figures(mine: list[dict]) -> dict:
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


def setting_seeds(setting: str, seed: int = BOOTSTRAP_SEED) -> tuple[int, int]:
    """One setting's bootstrap seeds (its summary's intervals, its P(improvement)'s), from `seed` and its name.

    Each setting draws from a generator of its own, so adding a setting (a game) to a study leaves
    every other setting's intervals as they were: one generator drawn over the settings in turn
    moved them all. The name enters through SHA-256, not `hash()`, which differs from process to process.
    """
    name = int.from_bytes(hashlib.sha256(setting.encode()).digest()[:8], "little")
    summary_seed, improvement_seed = np.random.SeedSequence([seed, name]).generate_state(2)
    return int(summary_seed), int(improvement_seed)


def setting_arms(
    scores: pd.DataFrame, seeds: list[dict], labels: dict[str, str], name: str, study_file: Path, window: int
) -> list[tuple[dict, dict]]:
    """Per setting and arm, (config, figures): the return report's, with the interval of TP's P(improvement)
    and the TP head's calibration over the arm's seeds; each setting bootstrapped by `setting_seeds`."""
    arms = []
    for setting in sorted(scores["setting"].unique()):
        summary_seed, improvement_seed = setting_seeds(setting)
        rng = np.random.default_rng(improvement_seed)
        for _, row in summarize(scores[scores["setting"] == setting], seed=summary_seed).iterrows():
            coeff = float(row["tp_coeff"])
            baseline = [s for s in seeds if s["setting"] == setting and s["tp_coeff"] == 0]
            mine = [s for s in seeds if s["setting"] == setting and s["tp_coeff"] == coeff]
            figures = return_figures(row, mine, baseline)
            if coeff != 0:
                figures = with_improvement_intervals(figures, mine, baseline, rng)
            figures.update(head_figures(mine))
            where = {"setting": setting, "label": labels[setting]}
            arms.append((arm_config(row, name, study_file, len(mine), window, where), figures))
    return arms


def settings_sections(
    scores: pd.DataFrame,
    seeds: list[dict],
    environments: dict[str, str],
    random: dict[str, float] | None,
    name: str,
    study_file: Path,
    window: int,
    args: argparse.Namespace,
) -> dict:
    """The JSON's `settings`, `aggregate` and `arms` of a study over several settings; each row also printed."""
    package_versions = versions(["ray", "torch"])
    labels = setting_labels(sorted(scores["setting"].unique()))
    tables = {
        setting: {
            "setting": setting,
            "label": labels[setting],
            "environment": environments[setting],
            "random_return": None if random is None else random[setting],
            "arms": [],
        }
        for setting in sorted(scores["setting"].unique())
    }
    arms = []
    for config, figures in setting_arms(scores, seeds, labels, name, study_file, window):
        arms.append(emit("learning_return", config, figures, package_versions))
        tables[config["setting"]]["arms"].append(
            {key: config[key] for key in ("tp_coeff", "seeds", "threshold", "reached_threshold", "verdict")}
            | {"figures": figures}
        )
    overall = aggregate_report(scores, labels, random, args)
    for arm in overall["arms"]:
        config = {
            "study": name, "study_file": study_path(study_file), "tp_coeff": arm["tp_coeff"], "arm": arm["arm"],
            "runs_per_setting": arm["runs_per_setting"], "normalisation": overall["normalisation"]["method"],
            "settings": arm["iqm_settings"],
        }  # fmt: skip
        emit("learning_return_aggregate", config, arm["figures"], package_versions)
    algorithms = {setting: setting.split(" ", 1)[0] for setting in tables}  # A setting starts with its algorithm.
    print(settings_table(tables, overall, algorithms))
    return {"settings": list(tables.values()), "aggregate": overall, "arms": arms}


def settings_report(
    study: Study, scores: pd.DataFrame, name: str, study_file: Path, window: int, args: argparse.Namespace
) -> None:
    """Report a study whose trials differ by a setting (the game): per setting and arm, and over the settings.

    `settings_sections` makes the figures; here the per-seed records (curves, TP head calibrations)
    and one figure with a panel per setting. The JSON adds `setting` and `label` to every arm and
    seed, `settings` and `aggregate`.
    """
    from rl_tp.analysis.figures import save, settings_side_by_side_figure

    labels = setting_labels(sorted(scores["setting"].unique()))
    environments = scores.groupby("setting")["environment"].first().to_dict()
    random = None
    if args.random_scores is not None:
        random = random_returns(environments, read_random_scores(args.random_scores), args.random_scores)
    seeds = [
        {
            "setting": score["setting"],
            "label": labels[score["setting"]],
            **return_seed(study, score, window, args.calibration_episodes),
        }
        for _, score in scores.iterrows()
    ]
    sections = settings_sections(scores, seeds, environments, random, name, study_file, window, args)
    figure = args.figure or args.results_dir / f"learning_{name}.png"
    figure = save(settings_side_by_side_figure(study, window, labels), figure)
    out = write_results(args, name, study, window_episodes=window, figure=str(figure), **sections, seeds=seeds)
    print(f"per-seed curves and figures: {out}\nper-setting curves: {figure}")


def rescore(path: Path) -> None:
    """Recompute a study-over-settings JSON's per-setting figures and aggregate from the per-seed scores it holds.

    For a study whose trials are gone (only the JSON was kept): its seeds' final return, AUC, threshold
    and steps to it are all that the figures read, so they are recomputed as `settings_report` makes
    them now, and rewritten in place; the seeds (curves, TP head calibrations), code, notes and figure stay.
    """
    record = json.loads(path.read_text())
    if "settings" not in record:
        sys.exit(f"learning.py: --rescore {path}: not the JSON of a study over several settings (no `settings`)")
    environments = {table["setting"]: table["environment"] for table in record["settings"]}
    random = {table["setting"]: table["random_return"] for table in record["settings"]}
    columns = ["setting", "tp_coeff", "seed", "final_return", "auc", "threshold", "steps_to_threshold"]
    scores = pd.DataFrame([{key: seed[key] for key in columns} for seed in record["seeds"]], columns=columns)
    scores = scores.astype({key: float for key in columns[3:]})
    scores["environment"] = scores["setting"].map(environments)
    scores["algorithm"] = scores["setting"].str.split(" ").str[0]  # A setting starts with its algorithm.
    first = record["arms"][0]["config"]
    aggregate = record["aggregate"]
    args = argparse.Namespace(
        aggregate_resamples=aggregate["resamples"], random_scores=aggregate["normalisation"]["random_scores"]
    )
    sections = settings_sections(
        scores,
        record["seeds"],
        environments,
        None if None in random.values() else random,
        record["study"],
        REPO / first["study_file"],
        record["window_episodes"],
        args,
    )
    path.write_text(json.dumps(record | sections, indent=1))
    print(f"re-scored: {path}")


def settings_table(tables: dict[str, dict], overall: dict, algorithms: dict[str, str]) -> str:
    """One row per setting and arm, then one per arm over the settings (`algorithms`: each setting's)."""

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
            steps = f"{fmt(f.get('steps_to_threshold_mean'), '{:,.0f}')} ({arm['reached_threshold']})"
            head = fmt(f.get("tp_head_corr_with_fraction_elapsed_mean"), "{:+.2f}")
            random = table["random_return"]
            mean = f.get("final_return_mean")
            ratio = "-" if not random or mean is None else f"{mean / random:.1f}"
            lines.append(
                f"{table['label']:<16} {label:<10} {arm['seeds']:>5} {interval(f, 'final_return_mean'):>24} "
                f"{interval(f, 'final_return_diff', '+.2f'):>24} {interval(f, 'final_return_p_improvement'):>20} "
                f"{fmt(f.get('auc_mean'), '{:.2f}'):>8} {interval(f, 'auc_diff', '+.2f'):>24} {steps:>24} "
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
