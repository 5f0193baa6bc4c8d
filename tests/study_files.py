"""What tests that run real studies share: the study file, the CLI run, and reading back what it wrote.

- `tiny_study(...)` writes the suite's small PPO-on-CartPole study text (each test module changes what it needs);
  `write_study(folder, text)` puts it in a file.
- `run_cli(...)` runs `python -m rl_tp.tune` to the end; `CliProcess` starts it and collects its output while the
  test watches it (with `tests.waiting.wait_until`).
- `read_csv`, `finished_trials`, `finished_progress` read a study folder, tolerating files that are being written;
  `check_no_gaps_no_duplicates` checks a trial's tables after an interrupt or a fault.
- `stub_trial` and `report_result` drive a driver-side Tune callback (e.g. `EpisodesCsvCallback`) without a study.
"""

import csv
import json
import os
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import yaml
from ray.train._internal.storage import StorageContext
from ray.tune.experiment import Trial

from rl_tp.recording.episodes import EPISODES_KEY
from tests.timescale import scaled
from tests.waiting import wait_for_exit

REPO = Path(__file__).resolve().parents[1]


# --- the study file ---------------------------------------------------------


def _flow(value: Any) -> str:
    """`value` as one line of YAML (a str is taken as YAML text already)."""
    if isinstance(value, str):
        return value
    return (
        yaml.safe_dump(value, default_flow_style=True, width=10_000, sort_keys=False)
        .strip()
        .removesuffix("...")
        .strip()
    )


def tiny_study(
    name: str = "tiny",
    *,
    algorithm: str = "PPO",
    env_id: str = "CartPole-v1",
    env_config: dict | None = None,
    coeff: Any = "{grid_search: [0.0, 0.5]}",
    seeds: Any = "[0, 1]",
    stop: dict | None = None,
    checkpoint: dict | None = None,
    failures: dict | None = None,
    rllib: dict | None = None,
    extra: str = "",
) -> str:
    """A study file's text: one trial per (coeff, seed), each on one CPU with no extra EnvRunner.

    The layout is fixed (tests read line numbers from it): name 1, algorithm 2, env 3, env.id 4,
    then [env.config], tp, tp.coeff, seeds, stop, its criteria, resources (2 lines), then the
    optional sections in this order and `extra` verbatim.
    """
    lines = [f"name: {name}", f"algorithm: {algorithm}", "env:", f"  id: {env_id}"]
    if env_config is not None:
        lines.append(f"  config: {_flow(env_config)}")
    lines += ["tp:", f"  coeff: {_flow(coeff)}", f"seeds: {_flow(seeds)}", "stop:"]
    lines += [f"  {key}: {_flow(value)}" for key, value in (stop or {"iterations": 2}).items()]
    lines += ["resources:", "  env_runners: 0", "  cpus_per_trial: 1"]
    for section, values in (("checkpoint", checkpoint), ("failures", failures), ("rllib", rllib)):
        if values:
            lines.append(f"{section}:")
            lines += [f"  {key}: {_flow(value)}" for key, value in values.items()]
    return "\n".join(lines) + "\n" + extra


def small_batches(batch: int = 256, minibatch: int = 128) -> dict[str, dict]:
    """The `rllib:` block of a fast PPO trial: one small batch per iteration, one epoch."""
    return {"training": {"train_batch_size_per_learner": batch, "minibatch_size": minibatch, "num_epochs": 1}}


def write_study(folder: Path, text: str, name: str = "study.yaml") -> Path:
    path = Path(folder) / name
    path.write_text(text)
    return path


def study_in_tmp(tmp_path_factory, text: str, name: str, storage: str = "results") -> tuple[Path, Path, Path]:
    """`NAME.yaml` holding `text` in a fresh folder: (the file, its `--storage-path`, the study folder a run writes).

    `name` is the study's `name:` in `text`, which names the study folder under the storage path.
    """
    root = tmp_path_factory.mktemp(name)
    config = write_study(root, text, f"{name}.yaml")
    return config, root / storage, root / storage / name


# --- running the CLI ----------------------------------------------------------


def cli_command(*argv: Any, module: str = "rl_tp.tune") -> list[str]:
    """`python -u -m MODULE ARGV...`"""
    return [sys.executable, "-u", "-m", module, *map(str, argv)]


def with_repo_on_path(env: dict[str, str] | None = None) -> dict[str, str]:
    """The environment with the repo root on PYTHONPATH (so Ray workers can import `tests`)."""
    env = dict(os.environ if env is None else env)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
    return env


def run_cli(
    *argv: Any, timeout: float = 300, module: str = "rl_tp.tune", env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    """Run the command to the end; a run past `timeout` fails the test with the output so far.

    `timeout`: idle-machine seconds, scaled by the suite's time factor (`tests/timescale.py`).
    """
    command = cli_command(*argv, module=module)
    timeout = scaled(timeout)
    try:
        return subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as error:
        output = (error.stdout or b"") + (error.stderr or b"")
        output = output.decode(errors="replace") if isinstance(output, bytes) else output
        raise AssertionError(
            f"`{' '.join(command)}` did not finish within {timeout:.0f} s; last output:\n{output[-3000:]}"
        ) from None


class CliProcess:
    """The command running in the background, its output (stdout and stderr) collected line by line.

    Use as a context manager: on leaving, a process that is still running is killed.
    """

    def __init__(self, *argv: Any, module: str = "rl_tp.tune", env: dict[str, str] | None = None) -> None:
        self.command = cli_command(*argv, module=module)
        self.process = subprocess.Popen(
            self.command, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        self.lines: list[str] = []
        self._reader = threading.Thread(target=lambda: self.lines.extend(self.process.stdout), daemon=True)
        self._reader.start()

    def output(self) -> str:
        return "".join(list(self.lines))

    def wait(self, timeout: float) -> int:
        """The exit status; fails the test (with the output's tail) past `timeout` (idle-machine seconds, scaled)."""
        return wait_for_exit(self.process, timeout, f"`{' '.join(self.command)}`", self.output)

    def __enter__(self) -> "CliProcess":
        return self

    def __exit__(self, *exc_info) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        self._reader.join(timeout=scaled(10))


# --- reading a study folder -----------------------------------------------------


def read_csv(path: Path) -> list:
    """The rows of a CSV file (e.g. `progress.csv`, `episodes.csv`) as dicts."""
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def _is_done(result_json: Path) -> bool:
    """Whether a trial's `result.json` (one JSON object per line) holds a result with `done: true`.

    A file not written yet, or a half-written last line, reads as not done (yet).
    """
    try:
        lines = result_json.read_text().splitlines()
    except FileNotFoundError:
        return False
    for line in lines:
        if '"done": true' in line:
            try:
                return bool(json.loads(line).get("done"))
            except json.JSONDecodeError:
                return False
    return False


def trial_dirs(study_dir: Path) -> list:
    """A study's trial folders (those with a `params.json`; the study folder also holds `analysis/`), sorted."""
    return sorted(p.parent for p in Path(study_dir).glob("*/params.json"))


def finished_trials(study_dir: Path) -> list:
    """Trial folders whose last result says `done`, sorted."""
    return sorted(p.parent for p in Path(study_dir).glob("*/result.json") if _is_done(p))


def finished_progress(study_dir: Path) -> dict:
    """Each finished trial's `progress.csv` text, by trial folder name (to check a resume left it alone)."""
    return {p.name: (p / "progress.csv").read_text() for p in finished_trials(study_dir)}


def check_no_gaps_no_duplicates(trial_dir: Path, last_iteration: int = None) -> list:
    """progress.csv has iterations 1..n exactly once; episodes.csv has each iteration's episodes once."""
    progress = read_csv(trial_dir / "progress.csv")
    iterations = [int(r["training_iteration"]) for r in progress]
    assert iterations == list(range(1, len(iterations) + 1)), (trial_dir.name, iterations)
    if last_iteration is not None:
        assert iterations[-1] == last_iteration, (trial_dir.name, iterations)
    episodes = read_csv(trial_dir / "episodes.csv")
    episode_iterations = [int(r["training_iteration"]) for r in episodes]
    assert episode_iterations == sorted(episode_iterations), trial_dir.name
    for row in progress:
        if row.get("env_runners/num_episodes"):
            count = episode_iterations.count(int(row["training_iteration"]))
            assert count == int(float(row["env_runners/num_episodes"])), (trial_dir.name, row["training_iteration"])
    return progress


# --- a trial without a study ----------------------------------------------------


def stub_trial(storage_path: Path, algorithm: str) -> Trial:
    """A stub Tune `Trial` of `algorithm` whose folder is `STORAGE_PATH/study/ALGORITHM_trial`; it starts nothing."""
    storage = StorageContext(
        storage_path=str(storage_path), experiment_dir_name="study", trial_dir_name=f"{algorithm}_trial"
    )
    return Trial(algorithm, config={}, stub=True, storage=storage, trial_id="abc_00000")


def report_result(callback, trial: Trial, iteration: int, episodes: list) -> dict:
    """Hand `callback` the result of `trial`'s `iteration` holding `episodes`, as the Tune driver does; the result."""
    result = {
        "training_iteration": iteration,
        "time_total_s": 1.5 * iteration,
        "env_runners": {"num_env_steps_sampled_lifetime": 100 * iteration},
        EPISODES_KEY: episodes,
    }
    callback.on_trial_result(iteration=iteration, trials=[trial], trial=trial, result=result)
    return result
