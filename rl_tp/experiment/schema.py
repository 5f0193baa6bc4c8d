"""The study schema: what a study YAML may say, checked before Ray starts.

`parse_study` turns the loaded mapping into a frozen `Study` or raises a
`StudyError` naming the key, its line and what is allowed. Settings that
describe a trial (environment, network, TP options, RLlib pass-through) may
be swept with Tune's own form, `{grid_search: [a, b]}`; settings that
describe the study as a whole (stop criteria, resources, checkpoints,
logging) may not, because Tune applies them to every trial alike.
"""

from __future__ import annotations

import difflib
import importlib.util
import inspect
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Optional, Tuple

from rl_tp.experiment import components
from rl_tp.experiment.errors import StudyError
from rl_tp.experiment.source import KeyLines

GRID = "grid_search"

SECTIONS: Dict[str, Tuple[str, ...]] = {
    "name": (),
    "algorithm": (),
    "env": ("id", "config"),
    "network": (),
    "tp": ("coeff", "clip", "estimator", "window", "ema_decay"),
    "seeds": (),
    "stop": ("env_steps", "wall_time_s", "target_return", "iterations"),
    "resources": ("env_runners", "envs_per_env_runner", "cpus_per_trial", "concurrent_trials"),
    "checkpoint": ("frequency", "keep"),
    "failures": ("max_failures",),
    "logging": ("wandb", "mlflow"),
    "rllib": (),
}
"""Top-level keys and, for fixed sections, their sub-keys (others are free-form)."""

FREE_FORM_SECTIONS = ("env.config", "logging.wandb", "logging.mlflow", "rllib")
REQUIRED = ("algorithm", "env", "seeds", "stop")

STOP_RESULT_KEYS = {
    "env_steps": "env_runners/num_env_steps_sampled_lifetime",
    "wall_time_s": "time_total_s",
    "target_return": "env_runners/episode_return_mean",
    "iterations": "training_iteration",
}
"""Stop criterion -> the Tune result key it bounds."""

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
    ("learners", "learner_config_dict"): "tp",
    ("training", "learner_config_dict"): "tp",
    ("callbacks", "callbacks_class"): "the runner",
}
"""RLlib settings that a study key sets; the pass-through may not set them too."""

LOGGERS = {"wandb": "wandb", "mlflow": "mlflow"}
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class StopCriteria:
    """When a trial ends: the first criterion reached stops it."""

    env_steps: Optional[float] = None
    wall_time_s: Optional[float] = None
    target_return: Optional[float] = None
    iterations: Optional[int] = None

    def as_tune_stop(self) -> Dict[str, float]:
        return {STOP_RESULT_KEYS[k]: v for k, v in self.__dict__.items() if v is not None}


@dataclass(frozen=True)
class Resources:
    """Per-trial parallelism and the CPUs a trial reserves in all.

    The main process (Tune's trial actor: driver and local learner) gets 1 CPU
    and the EnvRunners share the rest equally; with `cpus_per_trial <= 1` all
    processes share it equally (every process needs a non-zero share for Ray).
    """

    env_runners: int = 1
    envs_per_env_runner: int = 1
    cpus_per_trial: float = 2.0
    concurrent_trials: Optional[int] = None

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
    """Checkpoint every `frequency` iterations (0: only at the end); keep the newest `keep`."""

    frequency: int = 10
    keep: Optional[int] = 3


@dataclass(frozen=True)
class Study:
    """A validated study: everything Tune needs to run every trial."""

    file: str
    name: str
    algorithm: str
    env_id: Any
    env_config: Dict[str, Any]
    network: Any
    tp: Dict[str, Any]
    seeds: Tuple[int, ...]
    stop: StopCriteria
    resources: Resources
    checkpoint: CheckpointPolicy
    max_failures: int
    logging: Dict[str, Dict[str, Any]] = field(default_factory=dict)
    rllib: Dict[str, Dict[str, Any]] = field(default_factory=dict)
    key_lines: KeyLines = field(default_factory=dict, repr=False)
    overridden: Tuple[str, ...] = ()
    """Where keys came from, for errors found after parsing (cluster size)."""

    def param_space(self) -> Dict[str, Any]:
        """Tune's `param_space`: one trial's settings, with `grid_search` where swept."""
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
            },
            "rllib": self.rllib,
        }


def is_grid(value: Any) -> bool:
    return isinstance(value, dict) and GRID in value


class _Checker:
    """Knows the file and key lines, so every check can raise a precise StudyError."""

    def __init__(self, file: str, lines: KeyLines, overridden: Iterable[str]) -> None:
        self.file = file
        self.lines = lines
        self.overridden = set(overridden)

    def fail(self, key: str, message: str, allowed: Optional[str] = None) -> StudyError:
        """The error for `key`: from `--set` if it (or a key above it) was overridden, else with its line."""
        scopes = list(_key_and_parents(key))
        if any(scope in self.overridden for scope in scopes):
            return StudyError(self.file, f"{key} (from --set)", message, allowed)
        line = next((self.lines[scope] for scope in scopes if scope in self.lines), None)
        return StudyError(self.file, key, message, allowed, line)

    def mapping(self, value: Any, key: str) -> Dict[str, Any]:
        if value is None:
            return {}
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a mapping, got {_describe(value)}", "a mapping of keys to values")
        return value

    def known_keys(self, data: Dict[str, Any], prefix: str, allowed: Iterable[str]) -> None:
        allowed = tuple(allowed)
        for key in data:
            if key not in allowed:
                full = f"{prefix}.{key}" if prefix else str(key)
                close = difflib.get_close_matches(str(key), allowed, n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise self.fail(full, f"unknown key '{key}'{hint}", ", ".join(allowed))

    def sweepable(self, value: Any, key: str, check: Callable[[Any, str], Any]) -> Any:
        """Check a value that may be `{grid_search: [...]}`: every listed value must pass."""
        if not is_grid(value):
            return check(value, key)
        grid_key = f"{key}.{GRID}"
        if set(value) != {GRID}:
            extra = ", ".join(sorted(str(k) for k in value if k != GRID))
            raise self.fail(key, f"a grid_search mapping may hold only 'grid_search', found {extra}", "{grid_search: [v1, v2, ...]}")
        items = value[GRID]
        if not isinstance(items, list) or not items:
            raise self.fail(grid_key, "grid_search must list at least one value", "a non-empty list, e.g. [0, 0.5]")
        return {GRID: [check(item, f"{grid_key}[{i}]") for i, item in enumerate(items)]}

    def free_form(self, value: Any, key: str) -> Any:
        """Check the grid_search entries nested anywhere in a free-form block."""
        if is_grid(value):
            return self.sweepable(value, key, self.free_form)
        if isinstance(value, dict):
            return {k: self.free_form(v, f"{key}.{k}") for k, v in value.items()}
        return value

    def not_swept(self, value: Any, key: str) -> Any:
        if is_grid(value):
            raise self.fail(key, "cannot be swept: it applies to the whole study", "a single value")
        return value

    def number(self, value: Any, key: str, *, minimum: Optional[float] = None, strict: bool = False, integer: bool = False) -> Any:
        kind = "an integer" if integer else "a number"
        bound = ""
        if minimum is not None:
            bound = f" {'>' if strict else '>='} {minimum:g}"
        allowed = f"{kind}{bound}"
        ok_type = isinstance(value, int) if integer else isinstance(value, (int, float))
        if isinstance(value, bool) or not ok_type:
            if integer and isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise self.fail(key, f"must be {kind}, got {_describe(value)}", allowed)
        if value != value or (minimum is not None and (value <= minimum if strict else value < minimum)):
            raise self.fail(key, f"must be{bound}, got {value!r}", allowed)
        return value

    def string(self, value: Any, key: str, choices: Optional[Iterable[str]] = None) -> str:
        choices = tuple(choices) if choices is not None else None
        allowed = ", ".join(choices) if choices else "a string"
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"must be a non-empty string, got {_describe(value)}", allowed)
        if choices is not None and value not in choices:
            close = difflib.get_close_matches(value, choices, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise self.fail(key, f"unknown value '{value}'{hint}", allowed)
        return value

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, f"must be true or false, got {_describe(value)}", "true, false")
        return value


_LAST_SEGMENT = re.compile(r"(\[\d+\]|\.[^.\[]*)$")


def _key_and_parents(key: str) -> Iterable[str]:
    """`tp.coeff.grid_search[1]`, `tp.coeff.grid_search`, `tp.coeff`, `tp`."""
    while key:
        yield key
        parent = _LAST_SEGMENT.sub("", key)
        key = parent if parent != key else ""


def _describe(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, str):
        return f"the string {value!r}"
    return f"{type(value).__name__} {value!r}"


def parse_study(data: Dict[str, Any], lines: KeyLines, file: str, overridden: Iterable[str] = ()) -> Study:
    """Validate a loaded study mapping; raise StudyError on the first problem found."""
    c = _Checker(file, lines, overridden)
    c.known_keys(data, "", SECTIONS)
    for key in REQUIRED:
        if key not in data:
            message = "no stop criterion: the trials would never end" if key == "stop" else f"required key '{key}' is missing"
            allowed = ", ".join(SECTIONS["stop"]) if key == "stop" else None
            raise c.fail(key, message, allowed)

    name = data.get("name", Path(file).stem)
    name = c.string(c.not_swept(name, "name"), "name")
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
    env_id = c.sweepable(env["id"], "env.id", lambda v, k: _env_id(c, v, k))
    env_config = c.free_form(c.mapping(env.get("config"), "env.config"), "env.config")

    presets = components.network_presets()
    network = c.sweepable(data.get("network", components.DEFAULT_NETWORK), "network", lambda v, k: c.string(v, k, presets))

    tp = _tp_options(c, c.mapping(data.get("tp"), "tp"))
    seeds = _seeds(c, data["seeds"])
    stop = _stop(c, c.mapping(data["stop"], "stop"))
    resources = _resources(c, c.mapping(data.get("resources"), "resources"))
    checkpoint = _checkpoint(c, c.mapping(data.get("checkpoint"), "checkpoint"))
    failures = c.mapping(data.get("failures"), "failures")
    c.known_keys(failures, "failures", SECTIONS["failures"])
    max_failures = c.number(c.not_swept(failures.get("max_failures", 3), "failures.max_failures"), "failures.max_failures", minimum=-1, integer=True)
    logging = _logging(c, c.mapping(data.get("logging"), "logging"))
    rllib = _rllib(c, c.mapping(data.get("rllib"), "rllib"), config_class)

    return Study(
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
        max_failures=max_failures,
        logging=logging,
        rllib=rllib,
        key_lines=dict(lines),
        overridden=tuple(overridden),
    )


def _env_id(c: _Checker, value: Any, key: str) -> str:
    env_id = c.string(value, key)
    if not components.env_exists(env_id):
        import gymnasium as gym

        close = difflib.get_close_matches(env_id, list(gym.registry), n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise c.fail(key, f"environment '{env_id}' is not registered with gymnasium{hint}", "a registered gymnasium id, e.g. CartPole-v1, rl_tp/MiniPommerman-v0")
    return env_id


def _tp_options(c: _Checker, tp: Dict[str, Any]) -> Dict[str, Any]:
    from rl_tp.tp.estimators import ESTIMATORS

    c.known_keys(tp, "tp", SECTIONS["tp"])
    return {
        "coeff": c.sweepable(tp.get("coeff", 0.5), "tp.coeff", lambda v, k: float(c.number(v, k, minimum=0))),
        "clip": c.sweepable(tp.get("clip", True), "tp.clip", c.boolean),
        "estimator": c.sweepable(tp.get("estimator", "mean"), "tp.estimator", lambda v, k: c.string(v, k, ESTIMATORS)),
        "window": c.sweepable(tp.get("window", 100), "tp.window", lambda v, k: c.number(v, k, minimum=1, integer=True)),
        "ema_decay": c.sweepable(tp.get("ema_decay", 0.99), "tp.ema_decay", lambda v, k: _ema_decay(c, v, k)),
    }


def _ema_decay(c: _Checker, value: Any, key: str) -> float:
    value = float(c.number(value, key, minimum=0))
    if value >= 1.0:
        raise c.fail(key, f"must be below 1, got {value!r}", "a number in [0, 1)")
    return value


def _seeds(c: _Checker, seeds: Any) -> Tuple[int, ...]:
    allowed = "a non-empty list of distinct integers, e.g. [0, 1, 2]"
    c.not_swept(seeds, "seeds")
    if not isinstance(seeds, list) or not seeds:
        raise c.fail("seeds", f"must be a list of integers, got {_describe(seeds)}", allowed)
    seen: Dict[int, int] = {}
    for index, seed in enumerate(seeds):
        key = f"seeds[{index}]"
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise c.fail(key, f"seeds must be integers, got {_describe(seed)}", allowed)
        if seed in seen:
            raise c.fail(key, f"seed {seed} repeats seeds[{seen[seed]}]", allowed)
        seen[seed] = index
    return tuple(seeds)


def _stop(c: _Checker, stop: Dict[str, Any]) -> StopCriteria:
    c.known_keys(stop, "stop", SECTIONS["stop"])
    if not any(stop.get(k) is not None for k in SECTIONS["stop"]):
        raise c.fail("stop", "no stop criterion: the trials would never end", ", ".join(SECTIONS["stop"]))
    values: Dict[str, Any] = {}
    for key, value in stop.items():
        if value is None:
            continue
        full = f"stop.{key}"
        c.not_swept(value, full)
        if key == "target_return":
            values[key] = float(c.number(value, full))
        elif key == "iterations":
            values[key] = c.number(value, full, minimum=0, strict=True, integer=True)
        else:
            values[key] = float(c.number(value, full, minimum=0, strict=True))
    return StopCriteria(**values)


def _resources(c: _Checker, resources: Dict[str, Any]) -> Resources:
    c.known_keys(resources, "resources", SECTIONS["resources"])
    for key, value in resources.items():
        c.not_swept(value, f"resources.{key}")
    env_runners = c.number(resources.get("env_runners", 1), "resources.env_runners", minimum=0, integer=True)
    envs = c.number(resources.get("envs_per_env_runner", 1), "resources.envs_per_env_runner", minimum=1, integer=True)
    cpus = float(c.number(resources.get("cpus_per_trial", env_runners + 1), "resources.cpus_per_trial", minimum=1))
    concurrent = resources.get("concurrent_trials")
    if concurrent is not None:
        concurrent = c.number(concurrent, "resources.concurrent_trials", minimum=1, integer=True)
    return Resources(env_runners, envs, cpus, concurrent)


def _checkpoint(c: _Checker, checkpoint: Dict[str, Any]) -> CheckpointPolicy:
    c.known_keys(checkpoint, "checkpoint", SECTIONS["checkpoint"])
    frequency = c.number(c.not_swept(checkpoint.get("frequency", 10), "checkpoint.frequency"), "checkpoint.frequency", minimum=0, integer=True)
    keep = checkpoint.get("keep", 3)
    if keep is not None:
        keep = c.number(c.not_swept(keep, "checkpoint.keep"), "checkpoint.keep", minimum=1, integer=True)
    return CheckpointPolicy(frequency, keep)


def _logging(c: _Checker, logging: Dict[str, Any]) -> Dict[str, Dict[str, Any]]:
    c.known_keys(logging, "logging", SECTIONS["logging"])
    result = {}
    for tracker, options in logging.items():
        key = f"logging.{tracker}"
        if importlib.util.find_spec(LOGGERS[tracker]) is None:
            raise c.fail(key, f"the '{LOGGERS[tracker]}' package is not installed", f"pip install {LOGGERS[tracker]}, or remove {key}")
        result[tracker] = c.not_swept(c.mapping(options, key), key)
    return result


def _rllib(c: _Checker, rllib: Dict[str, Any], config_class: type) -> Dict[str, Dict[str, Any]]:
    c.known_keys(rllib, "rllib", RLLIB_METHODS)
    result: Dict[str, Dict[str, Any]] = {}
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


def _setting_names(config_class: type, method: str) -> Tuple[List[str], bool]:
    """Keyword arguments `config_class.<method>` accepts, over the whole class hierarchy.

    Subclasses pass unknown `**kwargs` up to `AlgorithmConfig`, so only a method
    whose every implementation takes `**kwargs` accepts arbitrary names.
    """
    names: List[str] = []
    takes_any = True
    for klass in config_class.__mro__:
        if method not in klass.__dict__:
            continue
        parameters = inspect.signature(klass.__dict__[method]).parameters.values()
        names += [p.name for p in parameters if p.name != "self" and p.kind is not inspect.Parameter.VAR_KEYWORD and p.name not in names]
        takes_any = takes_any and any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters)
    return names, takes_any


def check_fits_cluster(study: Study, trial_cpus: float, cluster_cpus: float, where: str) -> None:
    """Refuse a study whose trials cannot be placed: one trial reserves more CPUs than exist.

    `trial_cpus` is what Tune will reserve for the largest trial: `cpus_per_trial`
    plus any learner processes the `rllib:` block (or the algorithm) adds.
    """
    if trial_cpus > cluster_cpus:
        c = _Checker(study.file, study.key_lines, study.overridden)
        extra = "" if trial_cpus == study.resources.cpus_per_trial else f" ({study.resources.cpus_per_trial:g} + learners)"
        raise c.fail(
            "resources.cpus_per_trial",
            f"{trial_cpus:g} CPUs per trial{extra}, but {where} has {cluster_cpus:g}",
            f"at most {cluster_cpus:g} (shrink with --set resources.cpus_per_trial=... resources.env_runners=...)",
        )


def swept_keys(space: Any, prefix: Tuple[str, ...] = ()) -> List[Tuple[str, ...]]:
    """Paths of every `grid_search` in a param space (for labelling trials)."""
    if is_grid(space):
        return [prefix]
    if isinstance(space, dict):
        return [path for k, v in space.items() for path in swept_keys(v, prefix + (str(k),))]
    return []
