"""What every benchmark script shares: machine facts, versions, the code's commit, JSON lines, interleaved medians.

Each script prints one JSON line per measurement (`benchmark`, `config`,
`figures`, `machine`, `versions`, `commit`, and `label` when the run was
given one) and then a short table. Comparisons are ratios of figures measured
in the same run, interleaved (A, B, A, B, ...), and each figure is the median
of its repeats, so slow drift on a shared machine hits both sides alike.

`commit` is the code that was measured: `git rev-parse HEAD` of the checkout
that `rl_tp` is imported from, with `+dirty` when that checkout's files differ
from the commit. A row measured with another checkout's `rl_tp` on
`PYTHONPATH` (an older commit, for comparison) therefore names that commit,
and says with `benchmark_commit` which checkout's script measured it; `label`
(each script's `--label`) says in words what such a row is.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from importlib import metadata
from pathlib import Path

import numpy as np

from rl_tp.analysis.stats import bootstrap_interval
from rl_tp.recording.code_record import RESULTS_FOLDER
from rl_tp.recording.code_record import checkout_commit as rl_tp_checkout_commit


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


def checkout_commit(path: Path) -> str:
    """The commit of the git checkout holding `path` (rl-tp's own rule, `+dirty` if the code differs from it).

    Rows being written under `benchmarks/results/` do not make a checkout dirty: they are not the code measured.
    """
    return rl_tp_checkout_commit(path, exclude=(RESULTS_FOLDER,))


def code_provenance() -> dict[str, str]:
    """`commit` of the measured `rl_tp`, and `benchmark_commit` when the script's own checkout differs."""
    measured = checkout_commit(Path(importlib.util.find_spec("rl_tp").origin))
    script = checkout_commit(Path(__file__))
    return {"commit": measured} if script == measured else {"commit": measured, "benchmark_commit": script}


_RUN: dict[str, str] | None = None
"""What every row of this run says about its code (and its label), fixed by `begin_run`."""


def begin_run(label: str | None = None) -> dict[str, str]:
    """Fix what the rows of this run record about the code measured: call it before measuring.

    Taken once, so edits made to the tree while a long run goes on do not change what its rows
    say was measured. A script that does not call it gets it at its first row.
    """
    global _RUN
    _RUN = {**code_provenance(), **({"label": label} if label else {})}
    return _RUN


def emit(benchmark: str, config: dict, figures: dict, package_versions: dict[str, str]) -> dict:
    """Print one measurement as a JSON line (with the measured commit and the run's label) and return it."""
    record = {
        "benchmark": benchmark,
        "config": config,
        "figures": figures,
        "machine": machine(),
        "versions": package_versions,
        **(_RUN if _RUN is not None else begin_run()),
    }
    print(json.dumps(record), flush=True)
    return record


def add_label_argument(parser: argparse.ArgumentParser) -> None:
    """`--label TEXT`: what the rows are, in words (e.g. a comparison run with an older commit's code)."""
    parser.add_argument("--label", help='recorded in every row, e.g. "session 7\'s code, for comparison"')


def benchmark_parser(doc: str, quick_help: str) -> argparse.ArgumentParser:
    """What every benchmark script's command line starts with: its docstring's first line and `--quick`."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=quick_help)
    return parser


def parse_and_begin(parser: argparse.ArgumentParser) -> argparse.Namespace:
    """`--label` added, the arguments parsed and the run's code recorded (`begin_run`): a script's start."""
    add_label_argument(parser)
    args = parser.parse_args()
    begin_run(args.label)
    return args


def interleaved_runs(
    variants: Sequence[str], measure: Callable[[str], dict[str, float]], repeats: int
) -> dict[str, list[dict[str, float]]]:
    """Run `measure(variant)` for each variant in turn, `repeats` times: each variant's figures, repeat by repeat.

    The i-th run of every variant belongs to the same round, so a ratio of two variants can be
    taken round by round, between runs that met the machine in the same state.
    """
    samples: dict[str, list[dict[str, float]]] = {v: [] for v in variants}
    for _ in range(repeats):
        for variant in variants:
            samples[variant].append(measure(variant))
    return samples


def medians_of(samples: dict[str, list[dict[str, float]]]) -> dict[str, dict[str, float]]:
    """Each variant's median of each figure over its runs."""
    # A figure some repeat did not report (an optional timer) is left out rather than guessed.
    return {
        variant: {
            key: statistics.median(run[key] for run in runs) for key in set.intersection(*(set(run) for run in runs))
        }
        for variant, runs in samples.items()
    }


def interleaved_medians(
    variants: Sequence[str], measure: Callable[[str], dict[str, float]], repeats: int
) -> dict[str, dict[str, float]]:
    """Run `measure(variant)` for each variant in turn, `repeats` times; median of each figure."""
    return medians_of(interleaved_runs(variants, measure, repeats))


def alternating_blocks(
    sides: dict, blocks: int, block_s: float, clock: Callable[[], float]
) -> dict[object, list[float]]:
    """Each side's `clock` seconds per unit of its work, block by block, the sides taking turns call by call.

    `sides` maps a name to a call that does some work and returns how many units it did (env
    steps). Each block runs for about `block_s` of wall time; which side goes first alternates
    from block to block, so neither always runs on the other's warm caches. In-process A/B
    comparisons use it (`tp_overhead.py`, `worker_vs_plain.py`): whatever else the machine does
    falls on both sides alike.
    """
    per_unit: dict[object, list[float]] = {side: [] for side in sides}
    for block in range(blocks):
        order = list(sides) if block % 2 == 0 else list(reversed(sides))
        units, busy = dict.fromkeys(order, 0), dict.fromkeys(order, 0.0)
        start = time.perf_counter()
        while time.perf_counter() - start < block_s:
            for side in order:
                begun = clock()
                units[side] += sides[side]()
                busy[side] += clock() - begun
        for side in order:
            per_unit[side].append(busy[side] / units[side])
    return per_unit


Column = tuple[str, str, int, str]
"""A table column: its title, the figure it shows, its width and its format (`",.0f"`)."""


def print_ratio_table(results: Iterable[tuple[str, str, dict]], columns: Sequence[Column], ratio: Column) -> None:
    """The human table after the JSON lines: environment, variant, the columns, the `ratio` column and the
    ratio's 95% interval (its figures `<ratio>_ci_low` and `<ratio>_ci_high`, in the ratio's format)."""
    columns = [*columns, ratio]
    key, spec = ratio[1], ratio[3]
    width = 2 * len(format(1.0, spec)) + 1
    titles = " ".join(f"{title:>{w}}" for title, _, w, _ in columns)
    print()
    print(f"{'environment':<22} {'variant':<8} {titles} {'95% interval':>{width}}")
    for environment, algorithm, f in results:
        cells = " ".join(f"{f[figure]:>{w}{form}}" for _, figure, w, form in columns)
        interval = f"{f[key + '_ci_low']:{spec}}-{f[key + '_ci_high']:{spec}}"
        print(f"{environment:<22} {algorithm:<8} {cells} {interval:>{width}}")


def median_ratio_with_interval(numerators: Sequence[float], denominators: Sequence[float]) -> dict[str, float]:
    """The median of the blocks' ratios and its bootstrap 95% interval (`ratio`, `ci_low`, `ci_high`)."""
    ratios = np.asarray(numerators) / np.asarray(denominators)
    low, high = bootstrap_interval(ratios, rng=np.random.default_rng(0), statistic=np.median)
    return {"ratio": float(np.median(ratios)), "ci_low": low, "ci_high": high}


def ratio_figures(
    name: str, numerators: Sequence[float], denominators: Sequence[float], medians: dict[str, Sequence[float]]
) -> dict[str, float]:
    """A block comparison's figures: the median of each of `medians`, and the blocks' ratio `name` with its
    interval (`name`, `<name>_ci_low`, `<name>_ci_high`, from `median_ratio_with_interval`)."""
    ratio = median_ratio_with_interval(numerators, denominators)
    return {
        **{figure: float(np.median(values)) for figure, values in medians.items()},
        name: ratio["ratio"],
        f"{name}_ci_low": ratio["ci_low"],
        f"{name}_ci_high": ratio["ci_high"],
    }


def cpu_ticks() -> tuple[int, int] | None:
    """Clock ticks of all CPUs since boot, from /proc/stat: (stolen, total); None where there is none.

    On a virtual machine the hypervisor may run other guests on this machine's cores ("steal"
    time): a throughput measured while it took a third of the CPU is about a third low, for
    reasons that have nothing to do with the code measured (seen here: 22-33% in session 25).
    """
    try:
        with open("/proc/stat") as stat:
            fields = stat.readline().split()
    except OSError:
        return None
    if len(fields) < 9 or fields[0] != "cpu":
        return None
    # user nice system idle iowait irq softirq steal (guest time is already inside user and nice).
    ticks = [int(value) for value in fields[1:9]]
    return ticks[7], sum(ticks)


def idle_ticks() -> tuple[int, int]:
    """Clock ticks of all CPUs since boot, from /proc/stat: (idle + iowait, total): cores left unused."""
    with open("/proc/stat") as stat:
        fields = [int(x) for x in stat.readline().split()[1:]]
    return fields[3] + fields[4], sum(fields)


def idle_share(before: tuple[int, int], after: tuple[int, int]) -> float:
    """The share of all CPU time between two `idle_ticks()` readings that the cores spent idle."""
    return (after[0] - before[0]) / max(after[1] - before[1], 1)


def steal_share(before: tuple[int, int] | None, after: tuple[int, int] | None) -> float | None:
    """The share of all CPU time between two `cpu_ticks()` readings that the hypervisor took."""
    if before is None or after is None or after[1] <= before[1]:
        return None
    return (after[0] - before[0]) / (after[1] - before[1])


def figures_in_fresh_process(
    script: str, task: dict, cwd: str | None = None, env: dict[str, str] | None = None, timeout_s: float = 3600
) -> dict[str, float]:
    """Run `script --measurement TASK` in a new Python process; its figures are its last stdout line (JSON).

    A fresh process per measurement gives each run its own Ray and its own peak memory, and no run
    inherits another's warm caches. A failure or a run past `timeout_s` ends the benchmark with one line.
    The figures gain `cpu_steal_share`, the share of the machine's CPU time the hypervisor took
    while the measurement ran (`cpu_ticks`), where the machine reports it.
    """
    name = Path(script).name
    command = [sys.executable, script, "--measurement", json.dumps(task)]
    before = cpu_ticks()
    try:
        child = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s, cwd=cwd, env=env)
    except subprocess.TimeoutExpired:
        sys.exit(f"{name}: measurement {json.dumps(task)} ran past {timeout_s:g} s")
    if child.returncode != 0:
        sys.exit(
            f"{name}: measurement {json.dumps(task)} failed (exit {child.returncode}): "
            f"{child.stderr.strip().splitlines()[-1:]}"
        )
    figures = json.loads(child.stdout.strip().splitlines()[-1])
    share = steal_share(before, cpu_ticks())
    if share is not None:
        figures["cpu_steal_share"] = share
    return figures
