"""`load_results`: a Tune study folder -> tidy pandas tables, straight from disk.

A study folder is a Ray Tune experiment directory (`<storage>/<name>/`) with
one folder per trial holding `params.json` (the trial's settings),
`episodes.csv` (every training episode, written by the runner) and
`progress.csv` / `result.json` (Tune's per-iteration results). Everything is
read from those files, so no Ray cluster is needed and a study that is still
running can be read: missing, empty or half-written files give fewer rows and
a note in `Study.problems`, never an exception. So do damaged ones: a row that
cannot be read (a last line cut short, a line with more fields than the
header, a key value missing or not a number) is left out, and each trial with
such rows gets one note saying how many, per file, so that a damaged result
is never scored without a word.

Each trial's `params.json` also records the study file's `report:` keys
(`Study.reporting`): how the study is to be scored, which `rl-tp analyze` and
`benchmarks/learning.py` read from there (and the runner's own summary, for
its threshold and win-rate target).

Each trial is identified by its TP coefficient, its seed and its *setting*:
the algorithm, the environment and every other key that differs between the
study's trials (the runner's `params.json` holds the study's own keys,
`tp.coeff` and `seed`; plain RLlib configs, with
`learner_config_dict.tp_coeff`, are understood too).
"""

from __future__ import annotations

import csv
import io
import json
import re
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import pandas as pd

from rl_tp.analysis.errors import AnalysisError
from rl_tp.recording.code_record import read_code_record
from rl_tp.recording.outcomes import OUTCOMES
from rl_tp.recording.tables import EPISODE_COLUMNS as WRITTEN_EPISODE_COLUMNS
from rl_tp.recording.tables import EPISODES_FILE, OUTCOME, PROGRESS_FILE

PARAMS_FILE = "params.json"
CHECKPOINT_MARKER = "rllib_checkpoint.json"
"""The file that makes a folder an RLlib algorithm checkpoint (`checkpoint_NNNNNN/`): evaluate, probe, restore."""
RESULT_FILE = "result.json"

IDENTITY_COLUMNS = ["trial", "algorithm", "environment", "setting", "tp_coeff", "seed"]
GROUP_KEYS = ["setting", "environment", "algorithm", "tp_coeff"]
"""One arm of a comparison: a setting (its environment and algorithm) and a TP coefficient; its trials are the seeds."""
EPISODE_COLUMNS = IDENTITY_COLUMNS + ["episode"] + [column for column in WRITTEN_EPISODE_COLUMNS if column != "trial"]
ITERATION_COLUMNS = IDENTITY_COLUMNS + ["training_iteration", "env_steps", "time_total_s", "episode_return_mean"]
RESULT_KEYS = {
    "training_iteration": "training_iteration",
    "env_steps": "env_runners/num_env_steps_sampled_lifetime",
    "time_total_s": "time_total_s",
    "episode_return_mean": "env_runners/episode_return_mean",
}
TP_METRIC_PATTERN = re.compile(r"^learners/(?P<module>[^/]+)/(?P<metric>tp_\w+)$")
DEFAULT_MODULE = "default_policy"

COEFF_KEYS = ("tp.coeff", "learner_config_dict.tp_coeff")
SEED_KEYS = ("seed",)
NOT_SETTING_KEYS = COEFF_KEYS + SEED_KEYS + ("__trial_info__",)
ENV_PREFIXES = ("env.", "env_config.")
REPORT_PREFIX = "report."
"""The study file's `report:` keys in `params.json`: how trials are scored, not what they train, so never a setting."""


@dataclass(frozen=True)
class Reporting:
    """The study file's `report:` section as the trials' `params.json` record it (None: not set).

    The fields are the keys of `rl_tp.study.schema.ReportOptions`, which checks them
    in the study file. Each one is a default that a tool's own flag overrides:
    `threshold` (the return of "steps to threshold", `summary.trial_scores`),
    `win_rate_target` (a win rate whose first crossing is scored besides 50% and 80%,
    `outcomes.trial_outcome_scores`) and `window` (episodes, or games, in the moving
    average both are read from).
    """

    threshold: float | None = None
    win_rate_target: float | None = None
    window: int | None = None


@dataclass
class Study:
    """A study as tables. `problems` lists what could not be read (a running study has some).

    `trials` has one row per trial: its identity (`IDENTITY_COLUMNS`), its newest `checkpoint` and
    whether Tune `finished` it (True, False while running, interrupted or failed, None where the
    folder has no Tune results to say).
    """

    path: Path
    trials: pd.DataFrame
    episodes: pd.DataFrame
    iterations: pd.DataFrame
    problems: list[str] = field(default_factory=list)
    reporting: Reporting = field(default_factory=Reporting)
    code: dict[str, Any] = field(default_factory=dict)
    """The study folder's `code.json` (`rl_tp.recording.code_record`): the commit of each run, the loss
    reduction and the units of `tp.coeff`; empty for a study run before rl-tp wrote it."""

    @property
    def environments(self) -> list[str]:
        return sorted(self.trials["environment"].unique())

    @property
    def settings(self) -> list[str]:
        return sorted(self.trials["setting"].unique())


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, dict):
        flat: dict[str, Any] = {}
        for key, item in value.items():
            flat.update(_flatten(item, f"{prefix}{key}."))
        return flat
    return {prefix[:-1]: value}


def _first(flat: dict[str, Any], keys: tuple[str, ...], default: Any) -> Any:
    return next((flat[k] for k in keys if flat.get(k) is not None), default)


def _read_params(trial_dir: Path, problems: list[str]) -> dict[str, Any] | None:
    try:
        params = json.loads((trial_dir / PARAMS_FILE).read_text())
    except (OSError, ValueError) as error:
        problems.append(f"{trial_dir.name}: {PARAMS_FILE} unreadable ({type(error).__name__}); trial skipped")
        return None
    if not isinstance(params, dict):
        problems.append(f"{trial_dir.name}: {PARAMS_FILE} is not a mapping; trial skipped")
        return None
    return _flatten(params)


def _identities(flat_params: dict[str, dict[str, Any]]) -> pd.DataFrame:
    """One row per trial: algorithm, environment and setting labels, tp_coeff, seed."""
    keys = sorted({k for flat in flat_params.values() for k in flat})
    varying = [
        k
        for k in keys
        if k not in NOT_SETTING_KEYS
        and not k.startswith(REPORT_PREFIX)
        and len({json.dumps(f.get(k), sort_keys=True, default=str) for f in flat_params.values()}) > 1
    ]
    rows = []
    for trial, flat in flat_params.items():
        env = flat.get("env.id", flat.get("env"))
        algorithm = flat.get("algorithm") or trial.split("_", 1)[0]
        env_parts = [
            f"{k.split('.', 1)[1]}={flat.get(k)}" for k in varying if k.startswith(ENV_PREFIXES) and k != "env.id"
        ]
        other_parts = [
            f"{k}={flat.get(k)}" for k in varying if not k.startswith(ENV_PREFIXES) and k not in ("env", "algorithm")
        ]
        environment = " ".join([str(env)] + env_parts)
        rows.append(
            {
                "trial": trial,
                "algorithm": str(algorithm),
                "environment": environment,
                "setting": " ".join([str(algorithm), environment] + other_parts),
                "tp_coeff": float(_first(flat, COEFF_KEYS, 0.0)),
                "seed": int(_first(flat, SEED_KEYS, -1)),
            }
        )
    return pd.DataFrame(rows, columns=IDENTITY_COLUMNS)


@dataclass
class _Skipped:
    """The rows of one file that could not be read and were left out."""

    file: str
    rows: int = 0
    """Complete lines that are not a row of the file: more fields than the header, or a value that must be a
    number (`training_iteration`, an episode's return and length) and is not."""
    cut_short: bool = False
    """The last line has no newline: a writer appends whole lines, so it is being written, or the file was cut."""

    @property
    def total(self) -> int:
        return self.rows + int(self.cut_short)

    def describe(self) -> str:
        cut = " (the last cut short: being written, or the file was truncated)" if self.cut_short else ""
        return f"{self.file} {self.total}{cut}"


def _complete_lines(path: Path) -> tuple[str, bool]:
    """The file up to its last newline, and whether anything but blanks follows it (a line cut short).

    Undecodable bytes (garbage) become U+FFFD, so they make a row unreadable rather than the file.
    """
    text = path.read_text(errors="replace")
    end = text.rfind("\n") + 1
    return text[:end], bool(text[end:].strip())


def _records(text: str) -> int:
    """The CSV rows of `text` after its header, not counting the lines pandas skips as blank (empty, or only
    spaces): one per other line, unless a quoted value may hold a newline (then counted exactly, the slow way)."""
    if '"' not in text:
        return sum(1 for line in text.split("\n") if line.strip()) - 1
    return sum(1 for row in csv.reader(io.StringIO(text)) if len(row) > 1 or (row and row[0].strip())) - 1


def _read_csv(path: Path, problems: list[str]) -> tuple[pd.DataFrame, _Skipped]:
    """A CSV that may be missing, empty, damaged or end in a half-written line: its rows with no more fields
    than the header, and what was skipped.

    Both writers (`rl_tp.recording.tables`, `progress_csv`) write every row with as many fields as the header
    (padding the columns a row lacks), so a row with more is damage, never data. Rows with fewer are padded, as
    pandas does; one that lacks a value the analysis needs is dropped by `_drop_unreadable`.
    """
    skipped = _Skipped(path.name)
    if not path.exists():
        problems.append(f"{path.parent.name}: no {path.name} yet")
        return pd.DataFrame(), skipped
    try:
        text, skipped.cut_short = _complete_lines(path)
        rows = csv.reader(io.StringIO(text))
        header = next(rows, None)
        if not header:  # Not even a whole header: nothing was written yet, so nothing is skipped either.
            problems.append(f"{path.parent.name}: {path.name} is empty")
            return pd.DataFrame(), _Skipped(path.name)
        first = next((row for row in rows if len(row) > 1 or (row and row[0].strip())), [])
        # pandas skips the rows with more fields than the header, unless the first row has more: then it keeps
        # every row up to that length, cut short. So such a file's longer rows are taken out first.
        readable = _without_longer_rows(text, len(header)) if len(first) > len(header) else text
        frame = pd.read_csv(io.StringIO(readable), on_bad_lines="skip", index_col=False)
    except (OSError, csv.Error, pd.errors.ParserError) as error:
        problems.append(f"{path.parent.name}: {path.name} unreadable ({error})")
        return pd.DataFrame(), _Skipped(path.name)
    skipped.rows = _records(text) - len(frame)
    return frame, skipped


def _without_longer_rows(text: str, width: int) -> str:
    """`text` without its rows of more than `width` fields, written again by `csv` (slow: for damaged files)."""
    out = io.StringIO()
    csv.writer(out).writerows(row for row in csv.reader(io.StringIO(text)) if len(row) <= width)
    return out.getvalue()


def _read_result_json(path: Path) -> tuple[pd.DataFrame, _Skipped]:
    """Tune's `result.json` (one JSON object a line), flattened like `progress.csv`, and what was skipped."""
    skipped = _Skipped(path.name)
    text, skipped.cut_short = _complete_lines(path)
    rows = []
    for line in filter(str.strip, text.splitlines()):
        try:
            row = json.loads(line)
        except ValueError:
            row = None
        if isinstance(row, dict):
            rows.append(row)
        else:
            skipped.rows += 1
    return (pd.json_normalize(rows, sep="/") if rows else pd.DataFrame()), skipped


def _drop_unreadable(frame: pd.DataFrame, required: list[str], skipped: _Skipped) -> pd.DataFrame:
    """`frame` without the rows whose `required` values are not numbers; they count as skipped."""
    kept = frame.dropna(subset=required)
    skipped.rows += len(frame) - len(kept)
    return kept


def _numeric(frame: pd.DataFrame, columns: list[str]) -> pd.DataFrame:
    for column in columns:
        frame[column] = pd.to_numeric(frame[column], errors="coerce") if column in frame else float("nan")
    return frame


def _trial_episodes(trial_dir: Path, problems: list[str]) -> tuple[pd.DataFrame, _Skipped]:
    """The trial's episodes, and the rows skipped; `outcome` is win/loss/tie or NaN (no outcome, or a file from
    before the column)."""
    raw, skipped = _read_csv(trial_dir / EPISODES_FILE, problems)
    columns = [column for column in WRITTEN_EPISODE_COLUMNS if column not in ("trial", OUTCOME)]
    frame = _numeric(raw.copy(), columns)[columns] if len(raw) else pd.DataFrame(columns=columns)
    frame[OUTCOME] = raw[OUTCOME].where(raw[OUTCOME].isin(OUTCOMES)).astype(object) if OUTCOME in raw else float("nan")
    frame = _drop_unreadable(frame, ["training_iteration", "episode_return", "episode_length"], skipped)
    # Rows are appended in completion order within an iteration: keep it (stable sort).
    frame = frame.sort_values("training_iteration", kind="stable").reset_index(drop=True)
    frame.insert(0, "episode", range(1, len(frame) + 1))
    return frame, skipped


def _tp_columns(frame: pd.DataFrame) -> dict[str, str]:
    """Short TP metric name -> its result column, for the default module (else the first one)."""
    found: dict[str, dict[str, str]] = {}
    for column in frame.columns:
        match = TP_METRIC_PATTERN.match(str(column))
        if match:
            found.setdefault(match["module"], {})[match["metric"]] = column
    if not found:
        return {}
    return found.get(DEFAULT_MODULE) or found[sorted(found)[0]]


def _finished(raw: pd.DataFrame) -> bool | None:
    """Whether Tune ended the trial: its last result says `done` (a stop criterion reached). None: no `done` column.

    A trial still running, interrupted or failed has `done` false on its last row, so its last
    figures are not a final result.
    """
    if "done" not in raw:
        return None
    return str(raw["done"].iloc[-1]).strip().lower() in ("true", "1", "1.0")


def _trial_iterations(trial_dir: Path, problems: list[str]) -> tuple[pd.DataFrame, _Skipped, bool | None]:
    """The trial's iterations from `progress.csv` (else `result.json`), the rows skipped in the file read, and
    whether the trial finished (`_finished`; None without results)."""
    raw, skipped = _read_csv(trial_dir / PROGRESS_FILE, [])
    if raw.empty and (trial_dir / RESULT_FILE).exists():
        raw, skipped = _read_result_json(trial_dir / RESULT_FILE)
    if raw.empty:
        problems.append(f"{trial_dir.name}: no iteration results yet")
        return pd.DataFrame(columns=list(RESULT_KEYS)), skipped, None
    tp = _tp_columns(raw)
    frame = pd.DataFrame({short: raw[key] if key in raw else float("nan") for short, key in RESULT_KEYS.items()})
    for short, key in sorted(tp.items()):
        frame[short] = raw[key]
    frame = _drop_unreadable(_numeric(frame, list(frame.columns)), ["training_iteration"], skipped)
    return frame.sort_values("training_iteration", kind="stable").reset_index(drop=True), skipped, _finished(raw)


def _skipped_note(trial: str, skipped: list[_Skipped]) -> str | None:
    """One line for the trial's unreadable rows, per file (None when every row was read)."""
    damaged = [s for s in skipped if s.total]
    if not damaged:
        return None
    total = sum(s.total for s in damaged)
    return f"{trial}: skipped {total} unreadable row{'s' if total != 1 else ''}: " + "; ".join(
        s.describe() for s in damaged
    )


def _reporting(params: dict[str, dict[str, Any]], problems: list[str]) -> Reporting:
    """The `report:` keys every trial's params.json records; a key the trials disagree on is not used."""
    values: dict[str, Any] = {}
    for spec in fields(Reporting):
        key = f"{REPORT_PREFIX}{spec.name}"
        found = {json.dumps(flat.get(key)) for flat in params.values()}
        if len(found) > 1:
            problems.append(f"the trials' {PARAMS_FILE} disagree on {key} ({', '.join(sorted(found))}); not used")
            continue
        value = json.loads(found.pop())
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
            problems.append(f"{key} in {PARAMS_FILE} is {value!r}, not a number; not used")
            continue
        values[spec.name] = value
    return Reporting(**values)


def latest_checkpoint(trial_dir: Path) -> Path | None:
    """The trial's newest complete RLlib checkpoint (`checkpoint_NNNNNN/`), if any."""
    numbered = []
    for path in trial_dir.glob("checkpoint_*"):
        suffix = path.name.split("_", 1)[1]
        if suffix.isdigit() and (path / CHECKPOINT_MARKER).exists():
            numbered.append((int(suffix), path))
    return max(numbered)[1] if numbered else None


def _trial_dirs(root: Path) -> list[Path]:
    if not root.exists():
        raise AnalysisError(root, "does not exist")
    if not root.is_dir():
        raise AnalysisError(root, "is not a folder (expected a study folder, <storage>/<name>/)")
    if (root / PARAMS_FILE).exists():
        raise AnalysisError(root, f"is one trial's folder; pass the study folder that holds it ({root.parent})")
    dirs = sorted(p for p in root.iterdir() if p.is_dir() and (p / PARAMS_FILE).exists())
    if not dirs:
        raise AnalysisError(
            root,
            f"holds no study: no trial folder with {PARAMS_FILE} (expected a Tune study folder, <storage>/<name>/)",
        )
    return dirs


def _with_identity(frame: pd.DataFrame, identity: pd.Series, columns: list[str]) -> pd.DataFrame:
    frame = frame.copy()
    for column in IDENTITY_COLUMNS:
        frame[column] = identity[column]
    return frame[columns + [c for c in frame.columns if c not in columns]]


def _concat(frames: list[pd.DataFrame], columns: list[str]) -> pd.DataFrame:
    non_empty = [f for f in frames if len(f)]
    return pd.concat(non_empty, ignore_index=True) if non_empty else pd.DataFrame(columns=columns)


def load_results(path: str | Path) -> Study:
    """Read a finished or running study folder into `Study` tables.

    Raises `AnalysisError` only when `path` is not a study folder at all.
    Episodes are in the order they were completed, numbered from 1 per trial.
    """
    root = Path(path)
    dirs = _trial_dirs(root)
    problems: list[str] = []
    params = {d.name: flat for d in dirs if (flat := _read_params(d, problems)) is not None}
    if not params:
        raise AnalysisError(root, f"no trial's {PARAMS_FILE} could be read")
    trials = _identities(params)
    trials["checkpoint"] = [latest_checkpoint(root / t) for t in trials["trial"]]
    episodes, iterations, finished = [], [], []
    for _, identity in trials.iterrows():
        trial_dir = root / identity["trial"]
        trial_episodes, skipped_episodes = _trial_episodes(trial_dir, problems)
        trial_iterations, skipped_iterations, trial_finished = _trial_iterations(trial_dir, problems)
        finished.append(trial_finished)
        episodes.append(_with_identity(trial_episodes, identity, EPISODE_COLUMNS))
        iterations.append(_with_identity(trial_iterations, identity, ITERATION_COLUMNS))
        note = _skipped_note(identity["trial"], [skipped_iterations, skipped_episodes])
        if note:
            problems.append(note)
    trials["finished"] = pd.Series(finished, index=trials.index, dtype=object)
    order = ["setting", "tp_coeff", "seed", "trial"]
    trials = trials.sort_values(order).reset_index(drop=True)
    episode_frame = _concat(episodes, EPISODE_COLUMNS).sort_values(order + ["episode"], kind="stable")
    iteration_frame = _concat(iterations, ITERATION_COLUMNS).sort_values(order + ["training_iteration"], kind="stable")
    return Study(
        root,
        trials,
        episode_frame.reset_index(drop=True),
        iteration_frame.reset_index(drop=True),
        problems,
        _reporting(params, problems),
        read_code_record(root),
    )


def finished_only(study: Study) -> Study:
    """The study without the trials Tune has not finished, each left out with a note in `problems`.

    An unfinished trial's last figures are not its final result (a trial at 300k of 1M steps
    would be scored as if it had ended there), so a report of final results leaves it out and
    says so. Trials whose folder cannot say (`finished` None) are kept.
    """
    unfinished = study.trials.loc[study.trials["finished"].map(lambda value: value is False), "trial"].tolist()
    if not unfinished:
        return study
    reached = study.iterations.groupby("trial")["env_steps"].max()
    notes = [
        f"{trial}: not finished (at {reached.get(trial, 0):,.0f} env steps); left out until the study is resumed"
        for trial in unfinished
    ]

    def kept(frame: pd.DataFrame) -> pd.DataFrame:
        return frame[~frame["trial"].isin(unfinished)].reset_index(drop=True)

    return replace(
        study,
        trials=kept(study.trials),
        episodes=kept(study.episodes),
        iterations=kept(study.iterations),
        problems=[*study.problems, *notes],
    )
