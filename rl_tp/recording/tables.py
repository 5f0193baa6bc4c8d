"""The results pipeline's tables: a trial's `progress.csv` (one row per iteration) and `episodes.csv` (one per episode).

Both are CSV files keyed by `training_iteration` that grow by whole rows. This
module is the one place that names them and their columns, reads and rewrites
them, and drops the rows of replayed iterations: a trial restored from a
checkpoint older than its last row reports those iterations again, and their
earlier rows go first (`drop_replayed`), so every iteration appears once. A
rewrite is atomic (a temporary file, then `os.replace`): a reader, or a crash,
sees the old file or the new one, never half of one. A file written before a
column was added (`outcome`) is rewritten under the current header before
anything is appended to it (`conform_columns`).

The analysis (`rl_tp.analysis.study`) reads these files by the names and
columns defined here.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from pathlib import Path

PROGRESS_FILE = "progress.csv"
"""Per iteration: Tune's result keys, flattened with `/` (written by `progress_csv.ResumableCSVLoggerCallback`)."""
EPISODES_FILE = "episodes.csv"
"""Per episode: `EPISODE_COLUMNS` (written by `episodes.EpisodesCsvCallback`)."""
ITERATION = "training_iteration"
OUTCOME = "outcome"
"""`win` / `loss` / `tie` (`rl_tp.recording.outcomes`), empty for environments that report none.

Added after the first studies were run: files written before it lack the
column, and `conform_columns` brings one up to date before rows are appended."""
EPISODE_COLUMNS = ("trial", ITERATION, "env_steps", "wall_time_s", "episode_return", "episode_length", OUTCOME)

Header = list[str] | None
Rows = list[list[str]]


def read_table(path: Path) -> tuple[Header, Rows]:
    """The file's header (None for a missing or empty file) and its rows."""
    if not path.exists():
        return None, []
    with path.open(newline="") as handle:
        reader = csv.reader(handle)
        return next(reader, None), list(reader)


def write_table(path: Path, header: Sequence[str], rows: Rows) -> None:
    """Replace the file atomically with `header` and `rows`, each row padded to the header."""
    temporary = path.with_suffix(path.suffix + ".tmp")
    with temporary.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(row + [""] * (len(header) - len(row)) for row in rows)
    os.replace(temporary, path)


def append_rows(path: Path, header: Sequence[str], rows: Rows) -> None:
    """Append `rows`; a new file starts with `header`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    new_file = not path.exists()
    with path.open("a", newline="") as handle:
        writer = csv.writer(handle)
        if new_file:
            writer.writerow(header)
        writer.writerows(rows)


def iteration_of(row: list[str], column: int) -> int | None:
    """The row's training iteration, or None where it is missing or unreadable."""
    try:
        return int(float(row[column]))
    except (IndexError, ValueError):
        return None


def _column(header: Header) -> int | None:
    return header.index(ITERATION) if header and ITERATION in header else None


def last_iteration(path: Path) -> int | None:
    """The highest training iteration the file holds (None: no file, or no row with one)."""
    header, rows = read_table(path)
    column = _column(header)
    if column is None:
        return None
    return max((i for i in (iteration_of(row, column) for row in rows) if i is not None), default=None)


def rows_before(rows: Rows, column: int, iteration: int) -> Rows:
    """The one replay filter: rows of iterations before `iteration` (rows without a readable iteration are kept)."""
    return [row for row in rows if (found := iteration_of(row, column)) is None or found < iteration]


def conform_columns(path: Path, columns: Sequence[str]) -> None:
    """Rewrite the file under `columns` if its header differs (written by an older version); else leave it alone.

    Each value moves to its column by name; a column the old header lacks is
    left empty in the old rows, one `columns` lacks is dropped. Appending the
    current rows to an old file would put values under the wrong names.
    """
    header, rows = read_table(path)
    if header is None or header == list(columns):
        return
    write_table(
        path, columns, [[dict(zip(header, row, strict=False)).get(column, "") for column in columns] for row in rows]
    )


def drop_replayed(path: Path, iteration: int) -> Header:
    """Rewrite the file without the rows of `iteration` and later (they are being replayed); return its header."""
    header, rows = read_table(path)
    if header is None:
        return None
    column = _column(header)
    write_table(path, header, rows if column is None else rows_before(rows, column, iteration))
    return header
