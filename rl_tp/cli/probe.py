"""`rl-tp probe CHECKPOINT|TRIAL|STUDY`: is the TP target readable under a checkpoint's policy, and by what?

Plays `--episodes` episodes with the checkpoint's policy (sampled by
default, as in training), recording each step's observation, recurrent state,
trunk features, TP prediction and target i/N (N: the run's tracker, from the
checkpoint), then scores on held-out episodes the online head, a linear probe
on the trunk's features (and the recurrent state), a fresh copy of the
network trained on the target, the best constant and, for fixed-length
episodes, the clock (`rl_tp.analysis.probe`). Prints the scores, writes them
as JSON (`--out`, default `probe_<checkpoint>.json` beside the checkpoint)
and a figure beside the JSON (`.png`).

Loading a checkpoint unpickles it: only probe checkpoints you trust.
Bad input is one line, `error: WHERE: problem`, and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rl_tp.cli.common import BAD_INPUT, OK, OneLineParser, absolute, add_resamples_and_seed, guarded, positive_int

if TYPE_CHECKING:
    from rl_tp.analysis.probe.record import ProbeEpisode, TrackerLength
    from rl_tp.analysis.rollout import Agent

PROG = "rl-tp probe"
EPISODES = 50
MAX_ENV_STEPS = 50_000


def _fraction(text: str) -> float:
    value = float(text)
    if not 0 < value < 1:
        raise argparse.ArgumentTypeError(f"must be in (0, 1), got {value:g}")
    return value


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    from rl_tp.analysis.defaults import FIT_STEPS, HELD_OUT_FRACTION, MIN_EPISODES, MODES, PROBE_RESAMPLES, SAMPLED

    parser = OneLineParser(prog=prog, description="Is the TP target readable under a checkpoint's policy, and by what?")
    parser.add_argument(
        "checkpoint",
        type=Path,
        help="a checkpoint folder (<trial>/checkpoint_000004), a trial or a study folder (its newest checkpoint)",
    )
    parser.add_argument(
        "--episodes", type=int, default=EPISODES, help=f"episodes to play, >= {MIN_EPISODES} (default {EPISODES})"
    )
    parser.add_argument(
        "--max-env-steps",
        type=positive_int,
        default=MAX_ENV_STEPS,
        help=f"start no episode once this many steps are recorded (default {MAX_ENV_STEPS:,})",
    )
    parser.add_argument(
        "--held-out",
        type=_fraction,
        default=HELD_OUT_FRACTION,
        help=f"share of the episodes held out for scoring (default {HELD_OUT_FRACTION})",
    )
    parser.add_argument(
        "--fit-steps",
        type=positive_int,
        default=FIT_STEPS,
        help=f"most Adam steps for the fresh network, which stops once its loss stops improving (default {FIT_STEPS})",
    )
    parser.add_argument(
        "--mode",
        choices=MODES,
        default=SAMPLED,
        help="sampled: actions drawn from the policy, as in training (default); greedy: the most likely action",
    )
    add_resamples_and_seed(
        parser, PROBE_RESAMPLES, "bootstrap resamples over episodes", "seed of the episodes, the split and the fits"
    )
    parser.add_argument(
        "--out",
        type=Path,
        help="write the JSON here (default: probe_<checkpoint>.json beside the checkpoint); "
        "the figure goes beside it (.png)",
    )
    return parser


def _interval(score: dict[str, float | None]) -> str:
    if score["value"] is None:
        return "undefined"
    low, high = score["ci_low"], score["ci_high"]
    interval = f" [{low:+.2f}, {high:+.2f}]" if low is not None and high is not None else ""
    return f"{score['value']:+.2f}{interval}"


def score_lines(record: dict[str, Any]) -> list[str]:
    """One line per predictor: R^2 and correlation against the fitted target, with their intervals."""
    target = record["fit_target"]
    lines = [f"held-out scores against the {target} target [95% interval over episodes]:"]
    for scores in record["scores"].values():
        own = scores[target]
        lines.append(f"  {scores['label']:<42} R² {_interval(own['r2']):<22} r {_interval(own['pearson'])}")
    return lines


def _header(
    checkpoint: Path, agent: Agent, args: argparse.Namespace, length: TrackerLength, episodes: list[ProbeEpisode]
) -> dict[str, Any]:
    """The JSON's opening keys: what was probed, by which code, how, and what was played."""
    from rl_tp.recording.code_record import rl_tp_commit

    lengths = [e.length for e in episodes]
    return {
        "checkpoint": str(checkpoint),
        "commit": rl_tp_commit(),
        "algorithm": agent.algorithm,
        "env": agent.env_id,
        "env_config": agent.env_config,
        "mode": args.mode,
        "seed": args.seed,
        "recurrent": agent.module.is_stateful(),
        "tracker": {"estimator": length.estimator, "episodes": length.episodes},
        "played": {
            "episodes": len(lengths),
            "steps": sum(lengths),
            "length_min": min(lengths),
            "length_max": max(lengths),
        },
    }


def _write_json(path: Path, record: dict[str, Any]) -> None:
    from rl_tp.analysis.errors import AnalysisError

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(record, indent=2, default=str) + "\n")
    except OSError as error:
        raise AnalysisError(path, f"cannot be written ({error.strerror or error})") from None


def main(argv: list[str] | None = None, prog: str = PROG) -> int:
    from rl_tp.analysis.defaults import MIN_EPISODES

    args = build_parser(prog).parse_args(argv)
    if args.episodes < MIN_EPISODES:
        print(
            f"error: --episodes: must be >= {MIN_EPISODES} (two to fit on, two held out), got {args.episodes}",
            file=sys.stderr,
        )
        return BAD_INPUT

    def run() -> int:
        from rl_tp._extras import require

        require("analysis")
        from rl_tp.analysis.defaults import SAMPLED
        from rl_tp.analysis.errors import AnalysisError
        from rl_tp.cli.evaluate import resolve_checkpoint

        given = absolute(args.checkpoint)
        checkpoint = resolve_checkpoint(given)
        # The probe imports torch and RLlib: only once the path is a checkpoint's (a wrong one is answered at once).
        from rl_tp.analysis.probe import probe
        from rl_tp.analysis.probe.figure import write_probe_figure
        from rl_tp.analysis.probe.fit import ModuleTPOutput, fresh_copy
        from rl_tp.analysis.probe.record import record_episodes, tracker_length
        from rl_tp.analysis.rollout import restore

        agent = restore(checkpoint)
        if checkpoint != given:
            print(f"checkpoint: {checkpoint}")
        length = tracker_length(checkpoint)
        episodes = record_episodes(agent, args.episodes, args.mode == SAMPLED, args.seed, args.max_env_steps)
        if len(episodes) < MIN_EPISODES:
            raise AnalysisError(
                "--max-env-steps",
                f"only {len(episodes)} episode(s) were played within {args.max_env_steps} steps; "
                f"the probe needs {MIN_EPISODES}",
            )
        result = probe(
            episodes,
            length.value,
            lambda: ModuleTPOutput(fresh_copy(agent.module, args.seed)),
            sequential=agent.module.is_stateful(),
            clip=agent.tp_clip,
            held_out_fraction=args.held_out,
            fit_steps=args.fit_steps,
            resamples=args.resamples,
            seed=args.seed,
        )
        record = {**_header(checkpoint, agent, args, length, episodes), **result.to_json()}
        header = f"{agent.algorithm} on {agent.env_id} ({args.mode}), N = {length.value:.1f}"
        print(f"{header} (tracker: {length.estimator} of {length.episodes} episodes)")
        played = record["played"]
        print(
            f"episodes: {played['episodes']} played ({played['steps']} steps, lengths {played['length_min']}-"
            f"{played['length_max']}); {len(result.fit_episodes)} fit, {len(result.held_out)} held out"
        )
        for line in score_lines(record):
            print(line)
        out = absolute(args.out) if args.out is not None else checkpoint.parent / f"probe_{checkpoint.name}.json"
        figure = write_probe_figure(result, out.with_suffix(".png"), header)
        _write_json(out, {**record, "figure": str(figure)})
        print(f"\nwrote {out}\nwrote {figure}")
        return OK

    return guarded(run)
