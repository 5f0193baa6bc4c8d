"""What every benchmark script shares: machine facts, versions, JSON lines, interleaved medians.

Each script prints one JSON line per measurement (`benchmark`, `config`,
`figures`, `machine`, `versions`) and then a short table. Comparisons are
ratios of figures measured in the same run, interleaved (A, B, A, B, ...), and
each figure is the median of its repeats, so slow drift on a shared machine
hits both sides alike.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
from collections.abc import Callable, Iterable, Sequence
from importlib import metadata


def machine() -> dict[str, object]:
    """CPU model and core count of this machine."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), cpu)
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count()}


def versions(packages: Iterable[str]) -> dict[str, str]:
    """Python and the given installed packages' versions."""
    found = {"python": platform.python_version()}
    for name in packages:
        found[name] = metadata.version(name)
    return found


def emit(benchmark: str, config: dict, figures: dict, package_versions: dict[str, str]) -> dict:
    """Print one measurement as a JSON line and return it."""
    record = {
        "benchmark": benchmark,
        "config": config,
        "figures": figures,
        "machine": machine(),
        "versions": package_versions,
    }
    print(json.dumps(record), flush=True)
    return record


def interleaved_medians(
    variants: Sequence[str], measure: Callable[[str], dict[str, float]], repeats: int
) -> dict[str, dict[str, float]]:
    """Run `measure(variant)` for each variant in turn, `repeats` times; median of each figure."""
    samples: dict[str, list[dict[str, float]]] = {v: [] for v in variants}
    for _ in range(repeats):
        for variant in variants:
            samples[variant].append(measure(variant))
    # A figure some repeat did not report (an optional timer) is left out rather than guessed.
    return {
        variant: {
            key: statistics.median(run[key] for run in runs) for key in set.intersection(*(set(run) for run in runs))
        }
        for variant, runs in samples.items()
    }
