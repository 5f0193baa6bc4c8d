"""Learning efficiency: A3C vs A3C-TP over seeds on small episodic tasks that train in minutes.

For each task it writes a study file, runs it with the project's own runner
(`python -m rl_tp.tune`), reads it back with the analysis library and prints,
per task and TP coefficient, env steps to a return threshold and the area
under the learning curve, each as mean over seeds with a 95% bootstrap
interval, plus the TP-vs-baseline difference, its interval and a Welch p-value.
It is not part of CI (it takes tens of minutes); `--quick` (CartPole, 2 seeds,
1,500 env steps per trial) is, to check the output.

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
`benchmarks/results/learning_<study>.json`. `--frozen-episodes N` adds, on a
return report, every seed's final checkpoint played with its weights held, N
games greedy and N sampled, and per arm their mean with its interval, TP's
difference and P(improvement) (`learning_frozen.py`; the paper's BipedalWalker
measure, taken once at the end).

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
not be read), so a table read mid-study compares final results only. Each
setting's intervals draw from a generator of its own (seeded by the study's
seed and the setting's name), so adding a game moves no other game's numbers.
`--rescore JSON` recomputes such a report's figures from the per-seed scores
its JSON holds, for a study whose trials are gone.

This file is the command line; the work is in its neighbours, one role each:
`learning_run.py` runs the studies, `learning_score.py` scores one setting and
`learning_games.py` reports a study over several settings.
"""

from __future__ import annotations

import sys
from pathlib import Path

from benchlib import benchmark_parser
from learning_games import AGGREGATE_RESAMPLES, rescore
from learning_run import RETURN_WINDOW, TASKS, frozen_study, small_tasks
from learning_score import (  # noqa: F401 - CALIBRATION_FILE and tp_head_calibration: study_archive.py's imports
    CALIBRATION_EPISODES,
    CALIBRATION_FILE,
    REPO,
    TARGET_WIN_RATE,
    WIN_RATE_WINDOW,
    tp_head_calibration,
)

from rl_tp.analysis.errors import AnalysisError
from rl_tp.cli.common import add_calibration_episodes, non_negative_int
from rl_tp.study.errors import StudyError

RESULTS_DIR = REPO / "benchmarks" / "results"


def main() -> None:
    parser = benchmark_parser(__doc__, "CartPole, 2 seeds, 1,500 env steps per trial")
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
    add_calibration_episodes(
        parser, CALIBRATION_EPISODES, "with --study: games per TP seed for its TP head's calibration"
    )
    parser.add_argument(
        "--frozen-episodes",
        type=non_negative_int,
        default=0,
        help="with --study on an env without a winner: games per mode (greedy, sampled) each seed's final checkpoint "
        "plays with its weights held (default 0: none; a trial's stored frozen_play.json is read regardless)",
    )
    parser.add_argument(
        "--rescore",
        type=Path,
        default=None,
        help="recompute a study-over-settings JSON's per-setting figures and aggregate from the per-seed scores it "
        "holds, in place (for a study whose trials are gone)",
    )
    args = parser.parse_args()
    try:
        if args.rescore is not None:
            return rescore(args.rescore)
        if args.study is not None:
            return frozen_study(args)
        return small_tasks(args)
    except AnalysisError as error:  # A study the analysis cannot use (no study there, no episode to score).
        sys.exit(f"learning.py: {error}")
    except StudyError as error:  # A --study file that is missing or not a YAML mapping.
        sys.exit(f"learning.py: {error.one_line()}")


if __name__ == "__main__":
    main()
