"""Carry a study's finished trials in the repository, so that a study can go on from a machine that lost them.

A study folder lives in Tune's storage (`results/`, outside git): a machine that is replaced
takes its finished trials with it, and `--resume` has nothing to resume. This keeps what the
analysis reads of each finished trial, compactly, under `benchmarks/results/studies/<study>/`,
one `<run>.tar.gz` per run folder (a run: one `rl-tp tune` of the study file, or of a part of
it chosen with `--set`). A trial is kept with its `params.json` and `episodes.csv` as the
runner wrote them, its `progress.csv` cut to the columns `rl_tp.analysis.study` reads, and,
for a TP trial, its TP head's calibration on its final checkpoint (`tp_calibration.json`,
as `benchmarks/learning.py` computes it) and, asked for with `--frozen-episodes N`, every
trial's final checkpoint played with its weights held (`frozen_play.json`, N games greedy and N
sampled, as `learning.py --frozen-episodes` plays them); the checkpoints themselves are left behind.

    python benchmarks/study_archive.py pack STUDY.yaml results/RUN [results/RUN ...] [--frozen-episodes 20]
    python benchmarks/study_archive.py missing STUDY.yaml | bash   # run what the archive lacks
    python benchmarks/study_archive.py unpack STUDY.yaml --into results
    python benchmarks/learning.py --study STUDY.yaml --analyse-only --storage-path results

`pack` refuses a trial whose settings are not one of the study file's trials, and a trial of
a cell (the study's swept values and seed) that another run already holds. `missing` prints
one `python -m rl_tp.tune` command per group of cells not yet archived, in the grid's order
(then the count of cells archived, on stderr), each a part of the study file chosen with `--set`,
so the study is completed with the file's own setting (one interrupted on the same machine
continues with the command and `--resume`; pack what finished before the machine goes).
`unpack` rebuilds one study folder, `<into>/<study>/`, from every run of the archive, with
one `code.json` that lists every run's commit.
"""

from __future__ import annotations

import argparse
import csv
import gzip
import io
import json
import sys
import tarfile
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from learning import CALIBRATION_EPISODES, CALIBRATION_FILE, tp_head_calibration  # The report's own.
from learning_frozen import FROZEN_PLAY_FILE, frozen_play

from rl_tp.analysis.errors import AnalysisError
from rl_tp.analysis.study import PARAMS_FILE, RESULT_KEYS, TP_METRIC_PATTERN, finished_only, load_results
from rl_tp.cli.common import add_calibration_episodes, non_negative_int
from rl_tp.recording.code_record import CODE_FILE
from rl_tp.recording.tables import EPISODES_FILE, PROGRESS_FILE
from rl_tp.study.errors import StudyError
from rl_tp.study.load import load_study_file
from rl_tp.study.trials import expand_trials
from rl_tp.tp.options import check_tp_options

REPO = Path(__file__).resolve().parents[1]
ARCHIVE_ROOT = REPO / "benchmarks" / "results" / "studies"
KEPT_PROGRESS = [*RESULT_KEYS.values(), "done"]
"""The `progress.csv` columns the analysis reads (besides the TP metrics): iterations, steps, `done`."""


class ArchiveError(Exception):
    """Bad input: reported as one line and exit status 2."""


@dataclass(frozen=True)
class Cell:
    """One trial of the study file: its swept values (dotted key -> value) and its full settings."""

    swept: tuple[tuple[str, Any], ...]
    settings: dict[str, Any]

    @property
    def label(self) -> str:
        return " ".join(f"{key}={value}" for key, value in self.swept)


def study_cells(study_file: Path) -> tuple[str, list[Cell]]:
    """The study's name and its trials as Tune would create them (`rl-tp tune --dry-run`'s list)."""
    try:
        study = load_study_file(str(study_file), [])
    except StudyError as error:
        raise ArchiveError(error.one_line()) from error
    cells = [
        Cell(tuple(sorted((".".join(path), value) for path, value in swept.items())), _plain(settings))
        for swept, settings in expand_trials(study)
    ]
    return study.name, cells


def _plain(value: Any) -> Any:
    """`value` as JSON would give it back (tuples as lists), so settings compare with a params.json."""
    return json.loads(json.dumps(value))


def _with_later_defaults(params: dict[str, Any]) -> dict[str, Any]:
    """`params` with the TP options added after it was written (`tp.head`, session 17) at their defaults.

    A trial recorded before an option existed ran that option's default, so it is the same cell.
    """
    return {**params, "tp": {**check_tp_options({}), **params.get("tp", {})}}


def _cell_of(params: dict[str, Any], cells: list[Cell], where: str, study_file: Path) -> Cell:
    params = _with_later_defaults(params)
    for cell in cells:
        if cell.settings == params:
            return cell
    raise ArchiveError(
        f"study_archive.py: {where}: its settings are none of {study_file}'s trials (a run of another file, "
        "or of this one with a setting changed); allowed: a run of the study file, parts of it chosen with --set"
    )


def _tar_add(tar: tarfile.TarFile, name: str, data: bytes) -> None:
    info = tarfile.TarInfo(name)
    info.size, info.mtime, info.mode = len(data), 0, 0o644
    tar.addfile(info, io.BytesIO(data))


def _trimmed_progress(path: Path) -> bytes:
    """`progress.csv` with only the columns the analysis reads, rows in the order written."""
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    columns = [c for c in rows[0] if c in KEPT_PROGRESS or TP_METRIC_PATTERN.match(c)] if rows else KEPT_PROGRESS
    out = io.StringIO()
    writer = csv.DictWriter(out, columns, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue().encode()


def _read_archive(archive: Path) -> dict[str, dict[str, bytes]]:
    """A run's tarball: member folder (a trial, or '' for the run's code.json) -> file name -> bytes."""
    members: dict[str, dict[str, bytes]] = defaultdict(dict)
    with tarfile.open(archive, "r:gz") as tar:
        for info in tar.getmembers():
            folder, _, name = info.name.rpartition("/")
            if not info.isfile() or "/" in folder or folder.startswith(".") or name.startswith("."):
                raise ArchiveError(
                    f"study_archive.py: {archive}: holds {info.name!r}, not written by `pack`; "
                    "allowed: plain files at TRIAL/FILE or the top (code.json)"
                )
            members[folder][name] = tar.extractfile(info).read()
    return members


def archived_cells(archive_dir: Path, study_file: Path) -> dict[str, tuple[str, str]]:
    """Cell label -> (run, trial folder) for every trial the archive holds; a cell held twice is refused."""
    _, cells = study_cells(study_file)
    held: dict[str, tuple[str, str]] = {}
    for archive in sorted(archive_dir.glob("*.tar.gz")):
        run = archive.name.removesuffix(".tar.gz")
        for folder, files in _read_archive(archive).items():
            if PARAMS_FILE not in files:
                continue
            cell = _cell_of(json.loads(files[PARAMS_FILE]), cells, f"{archive}: {folder}", study_file)
            if cell.label in held:
                raise ArchiveError(
                    f"study_archive.py: {archive_dir}: {cell.label} is held twice, by {held[cell.label][0]} and "
                    f"{run}; allowed: each cell in one run (delete one of the two tarballs)"
                )
            held[cell.label] = (run, folder)
    return held


def pack(
    study_file: Path, run_dir: Path, archive_dir: Path, calibration_episodes: int, frozen_episodes: int = 0
) -> list[str]:
    """Write `<archive_dir>/<run>.tar.gz` from the run's finished trials (replacing that run's earlier tarball).

    A trial's calibration and frozen play that the run's earlier tarball already holds for the same
    checkpoint and number of episodes are kept as they are, not played again: packing a run twice (after
    more of its trials finished) plays each checkpoint once. Returns one line per trial left out
    (unfinished) or kept without what its checkpoint would have given.
    """

    _, cells = study_cells(study_file)
    run = run_dir.name
    others = _held_elsewhere(archive_dir, study_file, run)
    finished = finished_only(load_results(run_dir))
    notes = [f"{run}: {problem}" for problem in finished.problems]
    earlier = archive_dir / f"{run}.tar.gz"
    packed = _read_archive(earlier) if earlier.exists() else {}

    def kept_or_computed(trial: str, name: str, checkpoint: Path, episodes: int, compute) -> bytes:
        """The earlier tarball's `trial/name` if made from this checkpoint and episode count, else computed."""
        stored = packed.get(trial, {}).get(name)
        if stored is not None:
            record = json.loads(stored)
            if record.get("checkpoint") == checkpoint.name and record.get("episodes_asked") == episodes:
                return stored
        return json.dumps({**compute(checkpoint, episodes), "episodes_asked": episodes}, indent=1).encode()

    buffer = io.BytesIO()
    with gzip.GzipFile(fileobj=buffer, mode="wb", mtime=0) as zipped, tarfile.open(fileobj=zipped, mode="w") as tar:
        if (run_dir / CODE_FILE).exists():
            _tar_add(tar, CODE_FILE, (run_dir / CODE_FILE).read_bytes())
        for _, trial in finished.trials.iterrows():
            if trial["finished"] is not True:  # No Tune results yet (a trial just started): nothing final to keep.
                notes.append(f"{run}/{trial['trial']}: no results yet, left out")
                continue
            folder = run_dir / trial["trial"]
            cell = _cell_of(json.loads((folder / PARAMS_FILE).read_text()), cells, str(folder), study_file)
            if cell.label in others:
                raise ArchiveError(
                    f"study_archive.py: {folder}: {cell.label} is already archived by run {others[cell.label]}; "
                    "allowed: a run whose cells the archive lacks (`study_archive.py missing` lists them)"
                )
            _tar_add(tar, f"{trial['trial']}/{PARAMS_FILE}", (folder / PARAMS_FILE).read_bytes())
            _tar_add(tar, f"{trial['trial']}/{EPISODES_FILE}", (folder / EPISODES_FILE).read_bytes())
            _tar_add(tar, f"{trial['trial']}/{PROGRESS_FILE}", _trimmed_progress(folder / PROGRESS_FILE))
            calibrate = float(trial["tp_coeff"]) != 0 and calibration_episodes > 0
            if not (calibrate or frozen_episodes > 0):
                continue
            if trial["checkpoint"] is None:
                notes.append(f"{run}/{trial['trial']}: no checkpoint, kept without its calibration or frozen play")
                continue
            checkpoint = Path(trial["checkpoint"])
            for wanted, name, episodes, compute in (
                (calibrate, CALIBRATION_FILE, calibration_episodes, tp_head_calibration),
                (frozen_episodes > 0, FROZEN_PLAY_FILE, frozen_episodes, frozen_play),
            ):
                if wanted:
                    data = kept_or_computed(trial["trial"], name, checkpoint, episodes, compute)
                    _tar_add(tar, f"{trial['trial']}/{name}", data)
    archive_dir.mkdir(parents=True, exist_ok=True)
    temporary = archive_dir / f".{run}.tar.gz.partial"
    temporary.write_bytes(buffer.getvalue())
    temporary.replace(archive_dir / f"{run}.tar.gz")
    return notes


def _held_elsewhere(archive_dir: Path, study_file: Path, run: str) -> dict[str, str]:
    if not archive_dir.exists():
        return {}
    return {label: owner for label, (owner, _) in archived_cells(archive_dir, study_file).items() if owner != run}


def missing_commands(study_file: Path, archive_dir: Path, storage_path: str) -> tuple[list[str], int, int]:
    """One `rl_tp.tune` command per group of cells the archive lacks (seeds together; both arms together
    where they lack the same seeds), the cells archived and the cells in all.

    The commands come in the grid's order: by the other swept values (a game) in the order the study's
    trials first reach them, then by arm, then by seed. Tune lists the trials arm by arm, so the order in
    which lacking cells turn up would put every baseline run before every TP-only run, however far down
    the grid the baseline's game is.
    """
    name, cells = study_cells(study_file)
    held = archived_cells(archive_dir, study_file) if archive_dir.exists() else {}
    rest_rank: dict[tuple, int] = {}
    coeff_rank: dict[Any, int] = {}
    lacking: dict[tuple, list[int]] = defaultdict(list)
    for cell in cells:
        swept = dict(cell.swept)
        rest_rank.setdefault(tuple((k, v) for k, v in cell.swept if k not in ("seed", "tp.coeff")), len(rest_rank))
        coeff_rank.setdefault(swept.get("tp.coeff"), len(coeff_rank))
        if cell.label not in held:
            lacking[tuple((k, v) for k, v in cell.swept if k != "seed")].append(swept["seed"])
    merged: dict[tuple, tuple[list[Any], list[int]]] = {}  # Cells that differ only by tp.coeff run together.
    for key, seeds in lacking.items():
        rest = tuple((k, v) for k, v in key if k != "tp.coeff")
        coeff = dict(key).get("tp.coeff")
        group = (rest, tuple(seeds))
        merged.setdefault(group, ([], list(seeds)))[0].append(coeff)

    def grid_position(item: tuple) -> tuple[int, int, int]:
        (rest, _), (coeffs, seeds) = item
        return rest_rank[rest], min(coeff_rank[c] for c in coeffs), min(seeds)

    taken = {archive.name.removesuffix(".tar.gz") for archive in archive_dir.glob("*.tar.gz")}
    commands = []
    for (rest, _), (coeffs, seeds) in sorted(merged.items(), key=grid_position):
        overrides = [f"{k}={json.dumps(v)}" for k, v in rest]  # JSON is YAML: --set reads it back as it was.
        if coeffs != [None]:
            overrides.append(f"tp.coeff={coeffs[0]}" if len(coeffs) == 1 else f"tp.coeff={{grid_search: {coeffs}}}")
        overrides.append(f"seeds={json.dumps(sorted(seeds))}")
        run = _run_name(name, rest, coeffs, taken)
        taken.add(run)
        sets = " ".join(f"--set '{o}'" for o in overrides)
        commands.append(f"python -m rl_tp.tune {study_file} {sets} --name {run} --storage-path {storage_path}")
    return commands, len(held), len(cells)


def _run_name(name: str, rest: tuple, coeffs: list[Any], taken: set[str]) -> str:
    words = [str(v) for _, v in rest] + ([f"tp{coeffs[0]:g}"] if len(coeffs) == 1 and coeffs[0] is not None else [])
    base = "_".join([name, *words])
    run, n = base, 2
    while run in taken:
        run, n = f"{base}_{n}", n + 1
    return run


def unpack(study_file: Path, archive_dir: Path, into: Path) -> tuple[Path, int]:
    """`<into>/<study>/`: every archived trial, and one code.json listing every run. Returns it and its trials."""
    name, _ = study_cells(study_file)
    archived_cells(archive_dir, study_file)  # Refuses an archive that holds a cell twice, or another study's trial.
    target = into / name
    if target.exists() and any(target.iterdir()):
        raise ArchiveError(
            f"study_archive.py: {target}: already exists and is not empty; allowed: a new folder "
            "(remove it, or pass --into another folder)"
        )
    code: dict[str, Any] = {}
    trials = 0
    for archive in sorted(archive_dir.glob("*.tar.gz")):
        run = archive.name.removesuffix(".tar.gz")
        for folder, files in _read_archive(archive).items():
            if not folder:
                code = _merged_code(code, json.loads(files[CODE_FILE]), run, archive)
                continue
            (target / folder).mkdir(parents=True)
            for file_name, data in files.items():
                (target / folder / file_name).write_bytes(data)
            trials += 1
    target.mkdir(parents=True, exist_ok=True)
    if code:
        (target / CODE_FILE).write_text(json.dumps(code, indent=1))
    return target, trials


def _merged_code(code: dict[str, Any], record: dict[str, Any], run: str, archive: Path) -> dict[str, Any]:
    """One code.json for runs that share what the loss means: each run's commits, named by its run."""
    shared = {k: v for k, v in record.items() if k != "runs"}
    if code and {k: v for k, v in code.items() if k != "runs"} != shared:
        raise ArchiveError(
            f"study_archive.py: {archive}: its code.json records another loss or units than the runs before it; "
            "allowed: runs of the same algorithm and loss"
        )
    runs = code.get("runs", []) + [{**r, "run": run} for r in record.get("runs", [])]
    return {**shared, "runs": runs}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    for command, text in (
        ("pack", "archive the finished trials of run folders"),
        ("missing", "print the runs that complete the study"),
        ("unpack", "rebuild the study folder from the archive"),
    ):
        sub = commands.add_parser(command, help=text)
        sub.add_argument("study", type=Path, help="the study file the runs ran (tune_configs/...)")
        sub.add_argument("--archive-dir", type=Path, help="default: benchmarks/results/studies/<study name>")
        if command == "pack":
            sub.add_argument("runs", type=Path, nargs="+", help="run folders (<storage>/<run name>)")
            add_calibration_episodes(sub, CALIBRATION_EPISODES, "games per TP trial")
            sub.add_argument(
                "--frozen-episodes",
                type=non_negative_int,
                default=0,
                help="games per mode (greedy, sampled) every trial's final checkpoint plays frozen (default 0: none)",
            )
        if command == "missing":
            sub.add_argument("--storage-path", default="results", help="where the printed runs write")
        if command == "unpack":
            sub.add_argument("--into", type=Path, default=Path("results"), help="storage folder (default results)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        name, cells = study_cells(args.study)
        archive_dir = args.archive_dir or ARCHIVE_ROOT / name
        if args.command == "pack":
            for run_dir in args.runs:
                if not run_dir.is_dir():
                    raise ArchiveError(f"study_archive.py: {run_dir}: no such run folder; allowed: <storage>/<run>")
                for note in pack(args.study, run_dir, archive_dir, args.calibration_episodes, args.frozen_episodes):
                    print(f"study_archive.py: note: {note}", file=sys.stderr)
            held = archived_cells(archive_dir, args.study)
            print(f"{archive_dir}: {len(held)} of {len(cells)} cells archived")
        elif args.command == "missing":
            commands, held, total = missing_commands(args.study, archive_dir, args.storage_path)
            for command in commands:  # One per line, each ended, for `| bash`; none prints nothing.
                print(command)
            sys.stdout.flush()  # The commands, then the count: in that order where both streams meet.
            print(f"study_archive.py: {archive_dir}: {held} of {total} cells archived", file=sys.stderr)
        else:
            target, trials = unpack(args.study, archive_dir, args.into)
            print(f"{target}: {trials} trials from {archive_dir}")
    except ArchiveError as error:
        print(error, file=sys.stderr)
        return 2
    except AnalysisError as error:  # A run folder that is not a study folder.
        print(f"study_archive.py: {error.one_line()}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
