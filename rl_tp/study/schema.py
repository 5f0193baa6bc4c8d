"""The study schema: what a study YAML may say, checked before Ray starts.

`parse_study` turns the loaded mapping into a frozen `Study` or raises a
`StudyError` naming the key, its line and what is allowed. Settings that
describe a trial (environment, network, TP options, RLlib pass-through) may
be swept with Tune's own forms, `{grid_search: [a, b]}` or the sampled
`{choice: [...]}`, `{uniform: [low, high]}`, `{loguniform: [low, high]}`;
settings that describe the study as a whole (stop criteria, resources,
checkpoints, logging, search, report) may not, because Tune applies them to every
trial alike.

The sections are dataclasses whose fields carry their checks
(`rl_tp.validation.option`); one checker (`StudyChecker`, which knows the
file and every key's line) validates them all. The `tp:` section is
`rl_tp.tp.options.TPOptions`, the spec `with_terminal_prediction` checks too.
"""

from __future__ import annotations

import importlib.util
import inspect
import re
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from rl_tp.study import components
from rl_tp.study.errors import StudyError
from rl_tp.study.source import KeyLines
from rl_tp.tp.options import TPOptions, check_tp_options
from rl_tp.validation import (
    GRID,
    Checker,
    Number,
    Section,
    Text,
    describe,
    did_you_mean,
    has_sampled,
    is_grid,
    key_and_parents,
    option,
    option_names,
)

__all__ = ["GRID", "SECTIONS", "Study", "StudyChecker", "check_fits_cluster", "is_grid", "parse_study", "swept_keys"]

STOP_RESULT_KEYS = {
    "env_steps": "env_runners/num_env_steps_sampled_lifetime",
    "wall_time_s": "time_total_s",
    "target_return": "env_runners/episode_return_mean",
    "iterations": "training_iteration",
}
"""Stop criterion -> the Tune result key it bounds."""

SCHEDULER_TIME_KEYS = {key: STOP_RESULT_KEYS[key] for key in ("iterations", "env_steps", "wall_time_s")}
"""What a scheduler's `time_attr` may count, by the stop criterion's name."""

DEFAULT_SCHEDULER_METRIC = STOP_RESULT_KEYS["target_return"]
SCHEDULERS = ("asha",)


@dataclass(frozen=True)
class StopCriteria:
    """When a trial ends: the first criterion reached stops it."""

    env_steps: float | None = option(None, Number(minimum=0, strict=True), nullable=True)
    wall_time_s: float | None = option(None, Number(minimum=0, strict=True), nullable=True)
    target_return: float | None = option(None, Number(), nullable=True)
    iterations: int | None = option(None, Number(minimum=0, strict=True, integer=True), nullable=True)

    def as_tune_stop(self) -> dict[str, float]:
        return {STOP_RESULT_KEYS[k]: v for k, v in self.__dict__.items() if v is not None}


@dataclass(frozen=True)
class Resources:
    """Per-trial parallelism and the CPUs a trial reserves in all.

    The main process (Tune's trial actor: driver and local learner) gets 1 CPU
    and the EnvRunners share the rest equally; with `cpus_per_trial <= 1` all
    processes share it equally (every process needs a non-zero share for Ray).
    `cpus_per_trial` defaults to `env_runners + 1`.
    """

    env_runners: int = option(1, Number(minimum=0, integer=True))
    envs_per_env_runner: int = option(1, Number(minimum=1, integer=True))
    cpus_per_trial: float = option(None, Number(minimum=1))
    concurrent_trials: int | None = option(None, Number(minimum=1, integer=True), nullable=True)
    gpus_per_learner: float = option(0, Number(minimum=0))  # IMPALA/APPO/PPO learners; A3C learns on CPUs

    def __post_init__(self) -> None:
        if self.cpus_per_trial is None:
            object.__setattr__(self, "cpus_per_trial", float(self.env_runners + 1))

    @property
    def cpus_for_main_process(self) -> float:
        if self.env_runners == 0:
            return self.cpus_per_trial
        if self.cpus_per_trial > 1.0:
            return 1.0
        return self.cpus_per_trial / (self.env_runners + 1)

    @property
    def cpus_per_env_runner(self) -> float:
        if self.env_runners == 0:
            return 0.0
        return (self.cpus_per_trial - self.cpus_for_main_process) / self.env_runners


@dataclass(frozen=True)
class CheckpointPolicy:
    """Checkpoint every `frequency` iterations (0: only at the end); keep the newest `keep` (null: all)."""

    frequency: int = option(10, Number(minimum=0, integer=True))
    keep: int | None = option(3, Number(minimum=1, integer=True), nullable=True)


@dataclass(frozen=True)
class Failures:
    """Restarts of a failed trial from its last checkpoint (-1: forever)."""

    max_failures: int = option(3, Number(minimum=-1, integer=True))


@dataclass(frozen=True)
class Scheduler:
    """A Tune trial scheduler; `asha` is Tune's `ASHAScheduler` (asynchronous successive halving).

    `time_attr` counts in the units of a stop criterion (`iterations`, `env_steps`,
    `wall_time_s`); `max_t` and `grace_period` are in that unit.
    """

    type: str = option("asha", Text(SCHEDULERS))
    metric: str = option(DEFAULT_SCHEDULER_METRIC, Text())
    mode: str = option("max", Text(("max", "min")))
    time_attr: str = option("iterations", Text(tuple(SCHEDULER_TIME_KEYS)))
    max_t: float = option(100, Number(minimum=0, strict=True))
    grace_period: float = option(1, Number(minimum=0, strict=True))
    reduction_factor: float = option(4, Number(minimum=1, strict=True))


def _win_rate(c: Checker, value: Any, key: str) -> float:
    """A share of games won, in (0, 1]: a target of 0 is met before the first game, one above 1 never."""
    rate = c.number(value, key)
    if not 0 < rate <= 1:
        raise c.fail(key, f"must be in (0, 1] (a share of games won), got {rate:g}", "a number in (0, 1]", value=rate)
    return rate


@dataclass(frozen=True)
class ReportOptions:
    """How the study is scored, so that `rl-tp analyze`, the runner's summary and `benchmarks/learning.py` agree.

    Every trial's `params.json` records them (`Study.settings_space`), and the analysis reads
    them from there (`rl_tp.analysis.study.Reporting`); each tool's own flag overrides them.
    `threshold`: the return whose first crossing by the moving average is "steps to threshold"
    (unset: per setting, the baseline's mean final return). `win_rate_target`: a win rate whose
    first crossing is scored besides 50% and 80%, for games with a winner. `window`: episodes
    (games) in the moving average that both are read from (unset: each tool's default).
    """

    threshold: float | None = option(None, Number(), nullable=True)
    win_rate_target: float | None = option(None, _win_rate, nullable=True)
    window: int | None = option(None, Number(minimum=1, integer=True), nullable=True)


@dataclass(frozen=True)
class Search:
    """Hyperparameter search: how often the sampled values are drawn, with which seed, and an optional scheduler."""

    num_samples: int = option(1, Number(minimum=1, integer=True))
    seed: int = option(0, Number(minimum=0, integer=True))
    scheduler: Scheduler | None = option(None, Section(Scheduler), nullable=True)


SECTIONS: dict[str, tuple[str, ...]] = {
    "name": (),
    "algorithm": (),
    "env": ("id", "config"),
    "network": (),
    "tp": option_names(TPOptions),
    "seeds": (),
    "stop": option_names(StopCriteria),
    "resources": option_names(Resources),
    "checkpoint": option_names(CheckpointPolicy),
    "failures": option_names(Failures),
    "logging": ("wandb", "mlflow"),
    "rllib": (),
    "search": option_names(Search),
    "report": option_names(ReportOptions),
}
"""Top-level keys and, for fixed sections, their sub-keys (others are free-form)."""

SUBSECTIONS: dict[str, tuple[str, ...]] = {"search.scheduler": option_names(Scheduler)}
"""Fixed sections nested one level deeper."""

FREE_FORM_SECTIONS = ("env.config", "logging.wandb", "logging.mlflow", "rllib")
REQUIRED = ("algorithm", "env", "seeds", "stop")

RLLIB_METHODS = (
    "api_stack",
    "checkpointing",
    "debugging",
    "env_runners",
    "environment",
    "evaluation",
    "fault_tolerance",
    "framework",
    "learners",
    "multi_agent",
    "offline_data",
    "reporting",
    "resources",
    "rl_module",
    "training",
)
"""`AlgorithmConfig` methods the `rllib:` block may call, as `method: {kwarg: value}`."""

OWNED_RLLIB_SETTINGS = {
    ("environment", "env"): "env.id",
    ("environment", "env_config"): "env.config",
    ("debugging", "seed"): "seeds",
    ("env_runners", "num_env_runners"): "resources.env_runners",
    ("env_runners", "num_envs_per_env_runner"): "resources.envs_per_env_runner",
    ("env_runners", "num_cpus_per_env_runner"): "resources.cpus_per_trial",
    ("resources", "num_cpus_for_main_process"): "resources.cpus_per_trial",
    ("learners", "num_gpus_per_learner"): "resources.gpus_per_learner",
    ("learners", "learner_config_dict"): "tp",
    ("training", "learner_config_dict"): "tp",
    ("callbacks", "callbacks_class"): "the runner",
}
"""RLlib settings that a study key sets; the pass-through may not set them too."""

LOGGERS = {"wandb": "wandb", "mlflow": "mlflow"}
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class Study:
    """A validated study: everything Tune needs to run every trial."""

    file: str
    name: str
    algorithm: str
    env_id: Any
    env_config: dict[str, Any]
    network: Any
    tp: dict[str, Any]
    seeds: tuple[int, ...]
    stop: StopCriteria
    resources: Resources
    checkpoint: CheckpointPolicy
    max_failures: int
    logging: dict[str, dict[str, Any]] = field(default_factory=dict)
    rllib: dict[str, dict[str, Any]] = field(default_factory=dict)
    search: Search = field(default_factory=Search)
    report: ReportOptions = field(default_factory=ReportOptions)
    key_lines: KeyLines = field(default_factory=dict, repr=False)
    overridden: tuple[str, ...] = ()
    """Where keys came from, for errors found after parsing (cluster size)."""

    def settings_space(self) -> dict[str, Any]:
        """One trial's settings as the study file writes them (sweeps as plain `{kind: [...]}` mappings)."""
        return {
            "algorithm": self.algorithm,
            "env": {"id": self.env_id, "config": self.env_config},
            "network": self.network,
            "tp": dict(self.tp),
            "seed": {GRID: list(self.seeds)},
            "resources": {
                "env_runners": self.resources.env_runners,
                "envs_per_env_runner": self.resources.envs_per_env_runner,
                "cpus_per_env_runner": self.resources.cpus_per_env_runner,
                "cpus_for_main_process": self.resources.cpus_for_main_process,
                "gpus_per_learner": self.resources.gpus_per_learner,
            },
            "rllib": self.rllib,
            "report": asdict(self.report),  # Not a setting: recorded for the analysis (params.json).
        }

    def param_space(self) -> dict[str, Any]:
        """Tune's `param_space`: `grid_search` where swept, Tune's search spaces where sampled."""
        from rl_tp.study.search import tune_space

        return tune_space(self.settings_space())

    @property
    def samples(self) -> bool:
        """Whether any setting is sampled (choice, uniform, loguniform) rather than only gridded."""
        return has_sampled(self.settings_space())

    def tune_config_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of `ray.tune.TuneConfig`: concurrency, samples, search algorithm, scheduler."""
        from rl_tp.study.search import tune_config_kwargs

        return tune_config_kwargs(self)


class StudyChecker(Checker):
    """Knows the file and key lines, so every check raises a precise StudyError."""

    study_keys = True

    def __init__(self, file: str, lines: KeyLines, overridden: Iterable[str]) -> None:
        self.file = file
        self.lines = lines
        self.overridden = set(overridden)

    def fail(self, key: str, message: str, allowed: str | None = None, **_: Any) -> StudyError:
        """The error for `key`: from `--set` if it (or a key above it) was overridden, else with its line."""
        scopes = list(key_and_parents(key))
        if any(scope in self.overridden for scope in scopes):
            return StudyError(self.file, f"{key} (from --set)", message, allowed)
        line = next((self.lines[scope] for scope in scopes if scope in self.lines), None)
        return StudyError(self.file, key, message, allowed, line)


def parse_study(data: dict[str, Any], lines: KeyLines, file: str, overridden: Iterable[str] = ()) -> Study:
    """Validate a loaded study mapping; raise StudyError on the first problem found."""
    c = StudyChecker(file, lines, overridden)
    c.known_keys(data, "", SECTIONS)
    for key in REQUIRED:
        if key not in data:
            message = (
                "no stop criterion: the trials would never end" if key == "stop" else f"required key '{key}' is missing"
            )
            allowed = ", ".join(SECTIONS["stop"]) if key == "stop" else None
            raise c.fail(key, message, allowed)

    name = c.string(c.not_swept(data.get("name", Path(file).stem), "name"), "name")
    if not NAME_PATTERN.match(name):
        raise c.fail("name", f"'{name}' is not a usable folder name", "letters, digits, '_', '.', '-'")

    algorithm = c.string(c.not_swept(data["algorithm"], "algorithm"), "algorithm", components.ALGORITHMS)
    try:
        config_class = components.algorithm_config_class(algorithm)
    except ImportError as error:
        raise c.fail("algorithm", f"{algorithm} cannot be loaded ({error})", ", ".join(components.ALGORITHMS)) from None

    env = c.mapping(data["env"], "env")
    c.known_keys(env, "env", SECTIONS["env"])
    if "id" not in env:
        raise c.fail("env", "required key 'id' is missing", "env: {id: <gymnasium id>, config: {...}}")
    env_id = c.sweepable(env["id"], "env.id", _env_id)
    env_config = c.free_form(c.mapping(env.get("config"), "env.config"), "env.config")
    network = c.sweepable(data.get("network", components.DEFAULT_NETWORK), "network", Text(components.network_presets))

    tp = check_tp_options(c.mapping(data.get("tp"), "tp"), c)
    seeds = _seeds(c, data["seeds"])
    stop = StopCriteria(**c.section(StopCriteria, c.mapping(data["stop"], "stop"), "stop"))
    if not stop.as_tune_stop():
        raise c.fail("stop", "no stop criterion: the trials would never end", ", ".join(SECTIONS["stop"]))
    resources = Resources(**c.section(Resources, c.mapping(data.get("resources"), "resources"), "resources"))
    checkpoint = CheckpointPolicy(
        **c.section(CheckpointPolicy, c.mapping(data.get("checkpoint"), "checkpoint"), "checkpoint")
    )
    failures = Failures(**c.section(Failures, c.mapping(data.get("failures"), "failures"), "failures"))
    logging = _logging(c, c.mapping(data.get("logging"), "logging"))
    rllib = _rllib(c, c.mapping(data.get("rllib"), "rllib"), config_class)
    search = Search(**c.section(Search, c.mapping(data.get("search"), "search"), "search"))
    report = ReportOptions(**c.section(ReportOptions, c.mapping(data.get("report"), "report"), "report"))

    study = Study(
        file=file,
        name=name,
        algorithm=algorithm,
        env_id=env_id,
        env_config=env_config,
        network=network,
        tp=tp,
        seeds=seeds,
        stop=stop,
        resources=resources,
        checkpoint=checkpoint,
        max_failures=failures.max_failures,
        logging=logging,
        rllib=rllib,
        search=search,
        report=report,
        key_lines=dict(lines),
        overridden=tuple(overridden),
    )
    _check_search(c, study)
    return study


def _env_id(c: Checker, value: Any, key: str) -> str:
    env_id = c.string(value, key)
    if not components.env_exists(env_id):
        import gymnasium as gym

        hint = did_you_mean(env_id, gym.registry, n=3, quoted=False)
        raise c.fail(
            key,
            f"environment '{env_id}' is not registered with gymnasium{hint}",
            "a registered gymnasium id, e.g. CartPole-v1, rl_tp/MiniPommerman-v0",
        )
    return env_id


def _seeds(c: Checker, seeds: Any) -> tuple[int, ...]:
    allowed = "a non-empty list of distinct integers, e.g. [0, 1, 2]"
    c.not_swept(seeds, "seeds")
    if not isinstance(seeds, list) or not seeds:
        raise c.fail("seeds", f"must be a list of integers, got {describe(seeds)}", allowed)
    seen: dict[int, int] = {}
    for index, seed in enumerate(seeds):
        key = f"seeds[{index}]"
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise c.fail(key, f"seeds must be integers, got {describe(seed)}", allowed)
        if seed in seen:
            raise c.fail(key, f"seed {seed} repeats seeds[{seen[seed]}]", allowed)
        seen[seed] = index
    return tuple(seeds)


def _check_search(c: Checker, study: Study) -> None:
    """What the `search:` section cannot know alone: repeats of identical trials, a grace period past `max_t`."""
    search = study.search
    if search.num_samples > 1 and not study.samples:
        raise c.fail(
            "search.num_samples",
            f"{search.num_samples} samples, but no setting is sampled (choice, uniform, loguniform), "
            "so every sample would repeat the same trials",
            "1, or a sampled setting such as rllib.training.lr: {loguniform: [1.0e-5, 1.0e-3]}",
        )
    scheduler = search.scheduler
    if scheduler is not None and scheduler.grace_period > scheduler.max_t:
        raise c.fail(
            "search.scheduler.grace_period",
            f"{scheduler.grace_period:g} is past max_t {scheduler.max_t:g}: no trial could be stopped early",
            f"a number in (0, {scheduler.max_t:g}]",
        )


def _logging(c: Checker, logging: dict[str, Any]) -> dict[str, dict[str, Any]]:
    c.known_keys(logging, "logging", SECTIONS["logging"])
    result = {}
    for tracker, options in logging.items():
        key = f"logging.{tracker}"
        if importlib.util.find_spec(LOGGERS[tracker]) is None:
            raise c.fail(
                key,
                f"the '{LOGGERS[tracker]}' package is not installed",
                f"pip install {LOGGERS[tracker]}, or remove {key}",
            )
        result[tracker] = c.not_swept(c.mapping(options, key), key)
    return result


def _rllib(c: Checker, rllib: dict[str, Any], config_class: type) -> dict[str, dict[str, Any]]:
    c.known_keys(rllib, "rllib", RLLIB_METHODS)
    result: dict[str, dict[str, Any]] = {}
    for method, kwargs in rllib.items():
        key = f"rllib.{method}"
        kwargs = c.mapping(kwargs, key)
        names, takes_any = _setting_names(config_class, method)
        for name in kwargs:
            owner = OWNED_RLLIB_SETTINGS.get((method, name))
            if owner is not None:
                raise c.fail(f"{key}.{name}", f"is set by the study key '{owner}'", f"set {owner} instead")
            if name not in names and not takes_any:
                c.known_keys({name: None}, key, names)
        result[method] = c.free_form(kwargs, key)
    return result


def _setting_names(config_class: type, method: str) -> tuple[list[str], bool]:
    """Keyword arguments `config_class.<method>` accepts, over the whole class hierarchy.

    Subclasses pass unknown `**kwargs` up to `AlgorithmConfig`, so only a method
    whose every implementation takes `**kwargs` accepts arbitrary names.
    """
    names: list[str] = []
    takes_any = True
    for klass in config_class.__mro__:
        if method not in klass.__dict__:
            continue
        parameters = inspect.signature(klass.__dict__[method]).parameters.values()
        names += [
            p.name
            for p in parameters
            if p.name != "self" and p.kind is not inspect.Parameter.VAR_KEYWORD and p.name not in names
        ]
        takes_any = takes_any and any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters)
    return names, takes_any


def check_fits_cluster(study: Study, trial_cpus: float, cluster_cpus: float, where: str) -> None:
    """Refuse a study whose trials cannot be placed: one trial reserves more CPUs than exist.

    `trial_cpus` is what Tune will reserve for the largest trial: `cpus_per_trial`
    plus any learner processes the `rllib:` block (or the algorithm) adds.
    """
    if trial_cpus > cluster_cpus:
        c = StudyChecker(study.file, study.key_lines, study.overridden)
        extra = (
            "" if trial_cpus == study.resources.cpus_per_trial else f" ({study.resources.cpus_per_trial:g} + learners)"
        )
        raise c.fail(
            "resources.cpus_per_trial",
            f"{trial_cpus:g} CPUs per trial{extra}, but {where} has {cluster_cpus:g}",
            f"at most {cluster_cpus:g} (shrink with --set resources.cpus_per_trial=... resources.env_runners=...)",
        )


def swept_keys(space: Any, prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    """Paths of every swept setting in a param space, gridded or sampled (for labelling trials)."""
    from ray.tune.search.sample import Domain

    if is_grid(space) or isinstance(space, Domain):
        return [prefix]
    if isinstance(space, dict):
        return [path for k, v in space.items() for path in swept_keys(v, prefix + (str(k),))]
    return []
