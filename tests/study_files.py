"""What tests that run real studies read back: CSV files and which trials have finished."""

import csv
from pathlib import Path


def read_csv(path: Path) -> list:
    """The rows of a CSV file (e.g. `progress.csv`, `episodes.csv`) as dicts."""
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def finished_trials(study_dir: Path) -> list:
    """Trial folders whose last result says `done`, sorted."""
    return sorted(p.parent for p in study_dir.glob("*/result.json") if '"done": true' in p.read_text())


def finished_progress(study_dir: Path) -> dict:
    """Each finished trial's `progress.csv` text, by trial folder name (to check a resume left it alone)."""
    return {p.name: (p / "progress.csv").read_text() for p in finished_trials(study_dir)}
