"""Run (or dry-run, or resume) a study with Ray Tune.

Everything that can be checked without Ray is checked first, so bad input
costs seconds and never leaves a half-started cluster behind. Study folders
are never reused: a new run refuses an existing folder and points at
`--resume` or `--name`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shlex
import signal
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rl_tp._seams.tune import graceful_stop_handler
from rl_tp.recording.code_record import read_code_record, record_code, started_overrides
from rl_tp.study.errors import StudyError
from rl_tp.study.load import load_study_file
from rl_tp.study.schema import Study, check_fits_cluster, swept_keys

DEFAULT_STORAGE = "results"


@dataclass
class RunOptions:
    """The command line, minus the study file."""

    overrides: list[str] = field(default_factory=list)
    dry_run: bool = False
    resume: bool = False
    address: str | None = None
    storage_path: str | None = None
    name: str | None = None
    dashboard_host: str = "127.0.0.1"
    dashboard: bool = True
    """Whether a local Ray starts its dashboard (a joined cluster's is its head node's)."""


RLLIB_VALIDATION_TAIL = " To suppress all validation errors"


@contextlib.contextmanager
def _quiet_rllib():
    """RLlib logs warnings while configs are built; a one-line error must stay one line."""
    rllib_logger = logging.getLogger("ray.rllib")
    level = rllib_logger.level
    rllib_logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        rllib_logger.setLevel(level)


def check_trials(study: Study) -> tuple[list[tuple[dict, dict]], float]:
    """Expand the study, make each trial's env once, and let RLlib validate every trial's config.

    The env is made as an EnvRunner will make it (a refused `env.config` fails here, not when a
    trial starts); RLlib validates the config as Tune will before placing the trial.

    Returns the trials and the most CPUs any one of them reserves.
    """
    from rl_tp.study.build import study_trainable
    from rl_tp.study.env_config import check_env_configs
    from rl_tp.study.trials import expand_trials

    trainable = study_trainable(study.algorithm)
    variants = expand_trials(study)
    check_env_configs(study, [settings for _, settings in variants])
    most_cpus = 0.0
    with _quiet_rllib():
        for index, (_, settings) in enumerate(variants, start=1):
            try:
                request = trainable.default_resource_request(settings)
                most_cpus = max(most_cpus, sum(bundle.get("CPU", 0.0) for bundle in request.bundles))
            except (ValueError, TypeError, KeyError, AttributeError) as error:
                message = " ".join(str(error).split()).split(RLLIB_VALIDATION_TAIL)[0]
                raise StudyError(
                    study.file,
                    "rllib",
                    f"trial {index} is rejected by RLlib: {message}",
                    "settings RLlib's AlgorithmConfig accepts",
                ) from None
    return variants, most_cpus


def dry_run(study: Study) -> int:
    """Print one line per trial and `N trials`."""
    from rl_tp.study.trials import describe_trial

    variants, _ = check_trials(study)
    for index, (swept, settings) in enumerate(variants, start=1):
        print(describe_trial(index, swept, settings))
    print(f"{len(variants)} trials")
    return 0


def _storage(options: RunOptions) -> str:
    storage = options.storage_path or DEFAULT_STORAGE
    return storage if "://" in storage else str(Path(storage).resolve())


def _study_exists(study_path: str) -> bool:
    from ray.tune import Tuner

    return Tuner.can_restore(study_path) if "://" in study_path else Path(study_path).exists()


def set_flags(overrides: list[str]) -> list[str]:
    """`--set KEY=VALUE` for each override, quoted for a shell."""
    return [f"--set {shlex.quote(override)}" for override in overrides]


def resume_command(study: Study, options: RunOptions) -> str:
    """The exact command that resumes this study, runnable as printed in a fresh shell here (no activated venv).

    It repeats the run's `--set` overrides: Tune restores the trials from its saved state, but the
    checks before Ray starts read the study file, and must read it as the run did.
    """
    from rl_tp.cli.common import command_prefix, shell_path

    command = f"{command_prefix()} tune {shell_path(study.file)} --resume"
    command += "".join(f" {flag}" for flag in set_flags(options.overrides))
    if options.storage_path:
        command += f" --storage-path {shell_path(_storage(options))}"
    if options.name:
        command += f" --name {shlex.quote(options.name)}"
    return command


def _next_commands(study_path: str) -> list[str]:
    """`next: COMMAND` (analyse the study), and the `make` form when run from the checkout."""
    from rl_tp.cli.common import command_prefix, make_hint, shell_path

    if "://" in study_path:
        return [f"next: copy {study_path} to local disk, then run `{command_prefix()} analyze <that folder>`"]
    lines = [f"next: {command_prefix()} analyze {shell_path(study_path)}"]
    hint = make_hint("analyze", study_path)
    if hint:
        lines.append(f"  or: {hint}")
    return lines


def summary_printer() -> Callable[[str], None]:
    """The end-of-run summary, with every module it needs imported now, before the study runs.

    A study runs for hours and its summary comes at the end. Imported then, the summary would be
    whatever the checkout holds by that time: an edit made meanwhile (a name moved from one module
    to another) ended a finished study with an ImportError traceback instead of its summary. Bound
    here, the summary is the code that started the run. (Ray workers started later still import
    the files as they are then: a long study is best run from a checkout nobody edits, docs/studies.md.)
    """
    from rl_tp.analysis.defaults import DEFAULT_WINDOW
    from rl_tp.analysis.errors import AnalysisError
    from rl_tp.analysis.study import finished_only, load_results
    from rl_tp.analysis.summary import CONSOLE_HEADER, SUMMARY_CSV, console_table, write_study_summary

    def print_summary(study_path: str) -> None:
        """The study's summary (the same definitions as `rl-tp analyze`), written to STUDY/analysis/ and printed."""
        if "://" in study_path:
            print(f"summary: not made for a study on {study_path.split('://')[0]}:// storage; `analyze` a local copy")
            return
        try:
            read = load_results(Path(study_path))
            study = finished_only(read)  # an interrupted run's unfinished trials have no final result yet
            left_out = len(read.trials) - len(study.trials)
            if left_out:
                print(f"summary: {left_out} unfinished trial(s) left out until the study is resumed")
            if study.episodes.empty:
                print("summary: no finished trial has reported an episode yet")
                return
            out = Path(study_path) / "analysis"
            table = write_study_summary(study, out, study.reporting.window or DEFAULT_WINDOW)
        except AnalysisError as error:
            print(f"summary: not made ({error})")
            return
        print(f"\n{CONSOLE_HEADER}")
        print(console_table(table))
        print(f"summary: {out / SUMMARY_CSV}")

    return print_summary


MOVED_MODULES = {
    "rl_tp.experiment": (
        "rl_tp.experiment, which the layout split (commit 9615948) divided into rl_tp.study, rl_tp.recording "
        "and rl_tp.cli",
        "b3fcf2c",
    ),
}
"""rl_tp packages that studies' saved Tune state may name but this rl_tp no longer has: what became of
each, and the last commit that had it (the code that can resume such a study)."""


def check_resumable(study: Study, study_path: str, how_to_resume: str) -> None:
    """Refuse, before Ray starts, a study whose saved Tune state names rl_tp modules that no longer exist.

    Tune pickled the study's callbacks, trainable and trial-name functions into `tuner.pkl` under
    the module names of the rl_tp that started it, and `Tuner.restore` unpickles that first. A
    study started before a module moved (the layout split) cannot be unpickled by this rl_tp,
    and would end in a traceback from `pickle` once Ray is up; this reads the same file the same
    way and says instead why and what to do. Its finished trials stay readable by `analyze`,
    which reads only the files the trials wrote.
    """
    import pickle

    import pyarrow.fs

    from rl_tp.cli.common import command_prefix, shell_path

    filesystem, path = pyarrow.fs.FileSystem.from_uri(study_path)
    with filesystem.open_input_stream(f"{path}/tuner.pkl") as stream:
        saved = stream.readall()
    try:
        pickle.loads(saved)
    except ModuleNotFoundError as error:
        missing = error.name or ""
        if not missing.startswith("rl_tp."):
            raise
        package = next((name for name in MOVED_MODULES if missing == name or missing.startswith(f"{name}.")), None)
        fate, last_commit = MOVED_MODULES.get(package, (missing, None))
        checkout = f"git worktree add ../rl-tp-old {last_commit}" if last_commit else "a checkout of it in ../rl-tp-old"
        raise StudyError(
            study.file,
            "--resume",
            f"{study_path} cannot be resumed by this rl-tp: it was started by an older one, and Tune's saved "
            f"state (tuner.pkl) names {fate}",
            f"resume it with the rl-tp that started it ({checkout}, then PYTHONPATH=../rl-tp-old "
            f"{how_to_resume}), or start it again here with --name NEW_NAME; its finished trials stay "
            f"readable: {command_prefix()} analyze {shell_path(study_path)}",
        ) from None


def check_study_folder(study: Study, options: RunOptions) -> str:
    """Return the study folder; refuse to overwrite one, or to resume a folder without a study (or an older rl-tp's)."""
    from ray.tune import Tuner

    study_path = f"{_storage(options).rstrip('/')}/{study.name}"
    if options.resume:
        if not Tuner.can_restore(study_path):
            raise StudyError(
                study.file,
                "--resume",
                f"{study_path} holds no study to resume",
                "a folder an earlier run of this study wrote (check --storage-path and --name)",
            )
        check_resumable(study, study_path, resume_command(study, options))
        check_same_overrides(study, study_path, options.overrides)
    elif _study_exists(study_path):
        raise StudyError(
            study.file,
            "name",
            f"the study folder {study_path} already exists and is never overwritten",
            "--resume to continue it, or --name NEW_NAME for a new study",
        )
    return study_path


def check_same_overrides(study: Study, study_path: str, overrides: list[str]) -> None:
    """Refuse a `--resume` whose `--set` overrides differ from the ones the study was started with.

    Tune resumes the trials from their saved settings whatever the command line says, so a
    changed `--set` would be ignored while the checks before Ray read the study as changed.
    Studies whose code.json predates the record of overrides (or remote ones) are not checked.
    """
    if "://" in study_path:
        return
    started = started_overrides(read_code_record(Path(study_path)))
    if started is None or started == list(overrides):
        return
    shown, given = (" ".join(set_flags(listed)) or "no --set" for listed in (started, overrides))
    raise StudyError(
        study.file,
        "--set",
        f"a resumed study keeps the settings it was started with ({shown}); this --resume has {given}",
        "--resume with the first run's own overrides (the printed resume command has them), or a new --name",
    )


def _run_config(study: Study, storage: str, swept: list[str]):
    from ray.tune import CheckpointConfig, FailureConfig, RunConfig

    from rl_tp.recording.episodes import EpisodesCsvCallback
    from rl_tp.recording.logging_callbacks import logger_callbacks
    from rl_tp.recording.metrics import TPMetricsCallback
    from rl_tp.recording.progress import BudgetCallback, progress_reporter
    from rl_tp.recording.progress_csv import ResumableCSVLoggerCallback
    from rl_tp.recording.tensorboard import ScalarTBXLoggerCallback

    return RunConfig(
        name=study.name,
        storage_path=storage,
        stop=study.stop.as_tune_stop(),
        checkpoint_config=CheckpointConfig(
            num_to_keep=study.checkpoint.keep,
            checkpoint_frequency=study.checkpoint.frequency,
            checkpoint_at_end=True,
        ),
        failure_config=FailureConfig(max_failures=study.max_failures),
        callbacks=[
            BudgetCallback(study.stop.as_tune_stop()),  # First: the loggers and the table see its keys.
            EpisodesCsvCallback(),
            TPMetricsCallback(),
            ResumableCSVLoggerCallback(),
            ScalarTBXLoggerCallback(),
            *logger_callbacks(study.logging),
        ],
        progress_reporter=progress_reporter(swept),
        verbose=1,
    )


def _connect(study: Study, options: RunOptions, trial_cpus: float) -> str | None:
    """Start or join Ray after checking one trial fits; return the dashboard URL (None: a local Ray without one)."""
    import ray

    from rl_tp.cli.dashboard import join_cluster, start_local_ray

    address = options.address or os.environ.get("RAY_ADDRESS")
    if not address:
        check_fits_cluster(study, trial_cpus, float(os.cpu_count() or 1), "this machine")
        return start_local_ray(options.dashboard_host, dashboard=options.dashboard)
    url = join_cluster(address)
    cpus = float(ray.cluster_resources().get("CPU", 0))
    try:
        check_fits_cluster(study, trial_cpus, cpus, f"the cluster at {address}")
    except StudyError:
        ray.shutdown()
        raise
    print(
        f"joined the Ray cluster at {address}: {sum(1 for n in ray.nodes() if n.get('Alive'))} nodes, {cpus:g} CPUs",
        flush=True,
    )
    return url


def _loss_reduction(study: Study) -> Any:
    """How the trials' loss is reduced: A3C's `loss_reduction` (the study's, else the code's default), else RLlib's."""
    from rl_tp.study.components import algorithm_config_class

    default = getattr(algorithm_config_class(study.algorithm)(), "loss_reduction", None)
    if default is None:
        return f"mean (RLlib's {study.algorithm} loss)"
    return study.rllib.get("training", {}).get("loss_reduction", default)


TUNE_SIGINT_SWITCH = "TUNE_DISABLE_SIGINT_HANDLER"
"""Tune's documented switch for its own SIGINT handler (read when `fit()` starts)."""


class InterruptRecord:
    """While a study runs, the only SIGINT handler: every SIGINT is recorded, so that the exit status can say so.

    Tune's own SIGINT handler stops the run gracefully but leaves nothing the driver can read once
    `fit()` returns, and it stays installed when no SIGINT came during the run, so a SIGINT that
    arrives while Tune winds down or the summary is printed was swallowed and the run exited 0.
    Here Tune's is switched off (`TUNE_DISABLE_SIGINT_HANDLER=1`) and this one is installed instead:
    the first SIGINT is recorded and handed to Tune's graceful stop (a last save of the experiment
    state: the unfinished trials resume); a second one, or one before Tune runs, raises
    KeyboardInterrupt, as Tune's own handler then would. The SIGINT handler and the switch are restored on exit.
    """

    def __init__(self) -> None:
        self.received = False
        self._previous_handler: Any = None
        self._previous_switch: str | None = None

    def __enter__(self) -> InterruptRecord:
        self._previous_switch = os.environ.get(TUNE_SIGINT_SWITCH)
        os.environ[TUNE_SIGINT_SWITCH] = "1"
        self._previous_handler = signal.signal(signal.SIGINT, self._on_sigint)
        return self

    def __exit__(self, *exc_info: object) -> None:
        signal.signal(signal.SIGINT, self._previous_handler)
        if self._previous_switch is None:
            os.environ.pop(TUNE_SIGINT_SWITCH, None)
        else:
            os.environ[TUNE_SIGINT_SWITCH] = self._previous_switch

    def _on_sigint(self, signum: int, frame: Any) -> None:
        first = not self.received
        self.received = True
        stop = graceful_stop_handler() if first else None
        if stop is None:
            raise KeyboardInterrupt
        stop(signum, frame)


def exit_status(interrupted: bool, failed: int, unfinished: int) -> int:
    """0 only for a study that ran to its end: no SIGINT, no failed trial, no unfinished one; else 1.

    A SIGINT counts even when every trial then reads as finished (it came as Tune was ending, or
    during the summary): the run was interrupted, and scripts that wait for it must be told so.
    """
    return 1 if interrupted or failed or unfinished else 0


def run_study(study: Study, options: RunOptions) -> int:
    """Run (or resume) every trial of `study`; print the summary. Returns the exit status."""
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")  # Tune's classic table shows our columns.
    # Tune's "snapshotting triggered multiple times" warning fires whenever trials checkpoint often
    # (every iteration in a short study); 0 is Tune's documented way to turn it off.
    os.environ.setdefault("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")
    study_path = check_study_folder(study, options)
    _, trial_cpus = check_trials(study)
    import ray
    from ray.tune import TuneConfig, Tuner

    from rl_tp._quiet import quiet_worker_lines
    from rl_tp.cli.dashboard import dashboard_instructions
    from rl_tp.study.build import study_trainable
    from rl_tp.study.trials import trial_dirname, trial_name

    url = _connect(study, options, trial_cpus)
    quiet_worker_lines()
    try:
        for line in dashboard_instructions(url):
            print(line, flush=True)
        trainable = study_trainable(study.algorithm)
        swept = ["/".join(path) for path in swept_keys(study.param_space())]
        if options.resume:
            tuner = Tuner.restore(study_path, trainable, resume_unfinished=True, resume_errored=True)
        else:
            tuner = Tuner(
                trainable,
                param_space=study.param_space(),
                tune_config=TuneConfig(
                    **study.tune_config_kwargs(),  # concurrency, samples, seeded search, scheduler
                    reuse_actors=False,
                    trial_name_creator=trial_name,
                    trial_dirname_creator=trial_dirname,
                ),
                run_config=_run_config(study, _storage(options), swept),
            )
        if "://" not in study_path:
            record_code(
                Path(study_path),
                study.algorithm,
                _loss_reduction(study),
                resumed=options.resume,
                overrides=options.overrides,
            )
        print_summary = summary_printer()
        with InterruptRecord() as interrupt:
            results = tuner.fit()
            print_summary(study_path)
            print(f"results: {study_path}")
            for line in _next_commands(study_path):
                print(line)
            unfinished = [r for r in results if r.error is None and not (r.metrics or {}).get("done")]
            status = exit_status(interrupt.received, len(results.errors), len(unfinished))
            if results.errors:
                for result in results:
                    if result.error is not None:
                        print(f"failed: {result.path}/error.txt", file=sys.stderr)
                print(
                    f"{len(results.errors)} trial(s) failed; retry them with `{resume_command(study, options)}`",
                    file=sys.stderr,
                )
            elif status:
                print(f"study interrupted: continue it with `{resume_command(study, options)}`", file=sys.stderr)
            return status
    finally:
        ray.shutdown()


def main_with_options(config_file: str, options: RunOptions) -> int:
    """Validate, then dry-run or run. StudyError propagates to the CLI."""
    study = load_study_file(config_file, options.overrides, options.name)
    if options.dry_run:
        return dry_run(study)
    return run_study(study, options)
