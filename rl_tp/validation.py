"""The one validation layer: option specs and the checker that enforces them.

A group of options is a frozen dataclass whose fields are declared with
`option(default, check, ...)`; `Checker.section` validates a mapping against
it (unknown keys with a did-you-mean, each value's type and range, Tune's
sweep forms where a field may be swept). The same specs serve the study file
(`rl_tp.study.schema`, whose checker turns a failure into the one-line
`error: FILE: KEY (line N): message; allowed: ...`) and the Python API
(`rl_tp.with_terminal_prediction`, which raises `OptionError`, a ValueError
reading `KEY must be EXPECTED, got VALUE`).

Sweep forms, written as Tune writes them: `{grid_search: [a, b]}` (every
value), `{choice: [a, b]}`, `{uniform: [low, high]}`, `{loguniform: [low,
high]}` (sampled; see the study file's `search:` section).

This module imports nothing from the rest of the package (and no Ray).

May import: nothing of rl_tp (a foundation module).
"""

from __future__ import annotations

import dataclasses
import difflib
import numbers
import re
from collections.abc import Callable, Iterable, Sequence
from typing import Any

GRID = "grid_search"
SAMPLED = ("choice", "uniform", "loguniform")
SWEEPS = (GRID,) + SAMPLED
"""The keys that make a mapping a sweep rather than a value."""

CONTINUOUS = ("uniform", "loguniform")

_NOTHING = object()
_SPEC = "rl_tp.option"


def did_you_mean(word: Any, choices: Iterable[str], n: int = 1, quoted: bool = True) -> str:
    """` (did you mean 'X'?)`: the closest of `choices` to `word` (difflib's ratio), or "" when none is close.

    Every unknown-key and unknown-value message (the study file, `--set`, `env.config`, the Python
    API) suggests through here, so they pick and word the suggestion alike. `n` > 1 lists up to n
    matches, best first and comma-separated; `quoted=False` leaves them unquoted (environment ids).
    """
    close = difflib.get_close_matches(str(word), list(choices), n=n)
    if not close:
        return ""
    shown = [f"'{match}'" for match in close] if quoted else close
    return f" (did you mean {', '.join(shown)}?)"


class OptionError(ValueError):
    """An option holds a value its spec refuses (the Python API's error)."""

    def __init__(
        self,
        key: str,
        message: str,
        allowed: str | None = None,
        *,
        expected: str | None = None,
        value: Any = _NOTHING,
    ) -> None:
        self.key = key
        self.message = message
        self.allowed = allowed
        self.expected = expected or allowed
        self.value = value
        super().__init__(self.api_text())

    def api_text(self) -> str:
        if self.value is not _NOTHING and self.expected:
            return f"{self.key} must be {self.expected}, got {self.value!r}"
        text = f"{self.key}: {self.message}"
        return f"{text}; allowed: {self.allowed}" if self.allowed else text


# --- what a value may be ---------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Number:
    """A number (an integer with `integer=True`), optionally bounded."""

    minimum: float | None = None
    strict: bool = False
    below: float | None = None
    """Exclusive upper bound."""
    integer: bool = False

    continuous = property(lambda self: not self.integer)

    def __call__(self, c: Checker, value: Any, key: str) -> Any:
        return c.number(value, key, minimum=self.minimum, strict=self.strict, below=self.below, integer=self.integer)


@dataclasses.dataclass(frozen=True)
class Boolean:
    continuous = False

    def __call__(self, c: Checker, value: Any, key: str) -> bool:
        return c.boolean(value, key)


@dataclasses.dataclass(frozen=True)
class Text:
    """A non-empty string, one of `choices` if given (a tuple, or a function returning one, looked up when checked)."""

    choices: None | Sequence[str] | Callable[[], Sequence[str]] = None
    continuous = False

    def __call__(self, c: Checker, value: Any, key: str) -> str:
        choices = self.choices() if callable(self.choices) else self.choices
        return c.string(value, key, choices)


@dataclasses.dataclass(frozen=True)
class Section:
    """A nested group of options (a mapping checked against the dataclass `spec`)."""

    spec: type
    continuous = False

    def __call__(self, c: Checker, value: Any, key: str) -> Any:
        return self.spec(**c.section(self.spec, c.mapping(value, key), key))


@dataclasses.dataclass(frozen=True)
class OptionSpec:
    check: Callable[[Checker, Any, str], Any]
    sweep: bool
    nullable: bool


def option(
    default: Any, check: Callable[[Checker, Any, str], Any], *, sweep: bool = False, nullable: bool = False
) -> Any:
    """A dataclass field with its check.

    `sweep`: the value may be a sweep (grid_search, choice, uniform, loguniform).
    `nullable`: an explicit `null` is accepted (and kept as None). A field whose
    default is None but is not nullable is filled in later (a derived default).
    """
    return dataclasses.field(default=default, metadata={_SPEC: OptionSpec(check, sweep, nullable)})


def option_names(spec: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(spec))


# --- sweeps ----------------------------------------------------------------


def sweep_kind(value: Any) -> str | None:
    """`grid_search`, `choice`, `uniform` or `loguniform` if `value` is a sweep mapping."""
    if isinstance(value, dict):
        return next((kind for kind in SWEEPS if kind in value), None)
    return None


def is_grid(value: Any) -> bool:
    return isinstance(value, dict) and GRID in value


def has_sampled(value: Any) -> bool:
    """Whether a (nested) value holds a sampled sweep (choice, uniform, loguniform)."""
    kind = sweep_kind(value)
    if kind in SAMPLED:
        return True
    if kind == GRID:
        return any(has_sampled(item) for item in value[GRID])
    if isinstance(value, dict):
        return any(has_sampled(item) for item in value.values())
    return False


SWEEP_FORMS = {
    GRID: "{grid_search: [v1, v2, ...]}",
    "choice": "{choice: [v1, v2, ...]}",
    "uniform": "{uniform: [low, high]}",
    "loguniform": "{loguniform: [low, high]}",
}


# --- the checker -----------------------------------------------------------


_LAST_SEGMENT = re.compile(r"(\[\d+\]|\.[^.\[]*)$")


def key_and_parents(key: str) -> Iterable[str]:
    """`tp.coeff.grid_search[1]`, `tp.coeff.grid_search`, `tp.coeff`, `tp`."""
    while key:
        yield key
        parent = _LAST_SEGMENT.sub("", key)
        key = parent if parent != key else ""


def describe(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, str):
        return f"the string {value!r}"
    return f"{type(value).__name__} {value!r}"


class Checker:
    """Checks values against specs; `fail` builds the error (override it to add a location)."""

    study_keys = False
    """Whether a field that cannot be swept says so ("applies to the whole study") when given a sweep."""

    def fail(self, key: str, message: str, allowed: str | None = None, **details: Any) -> Exception:
        """The error for `key`; `details` are OptionError's keyword-only `expected` and `value`."""
        return OptionError(key, message, allowed, **details)

    # Groups of options.

    def section(
        self,
        spec: type,
        data: dict[str, Any],
        prefix: str,
        *,
        sep: str = ".",
        sweep: Iterable[str] | None = None,
        forms: Sequence[str] = SWEEPS,
    ) -> dict[str, Any]:
        """Check `data` against the dataclass `spec`; return every field's checked value (defaults filled in).

        `sweep` narrows which fields may be swept (default: those declared `sweep=True`),
        `forms` which sweep forms are understood (the Python API takes only grid_search).
        """
        fields = dataclasses.fields(spec)
        self.known_keys(data, prefix, [f.name for f in fields], sep=sep)
        sweepable = None if sweep is None else set(sweep)
        result: dict[str, Any] = {}
        for f in fields:
            rule: OptionSpec = f.metadata[_SPEC]
            key = f"{prefix}{sep}{f.name}" if prefix else f.name
            value = data.get(f.name, f.default)
            if value is None and (rule.nullable or (f.name not in data and f.default is None)):
                result[f.name] = None
                continue
            may_sweep = rule.sweep if sweepable is None else f.name in sweepable
            if may_sweep:
                result[f.name] = self.sweepable(value, key, rule.check, forms=forms)
            elif rule.sweep or not self.study_keys:
                result[f.name] = rule.check(self, value, key)
            else:
                result[f.name] = rule.check(self, self.not_swept(value, key), key)
        return result

    def mapping(self, value: Any, key: str) -> dict[str, Any]:
        if value is None:
            return {}
        if not isinstance(value, dict):
            raise self.fail(
                key, f"must be a mapping, got {describe(value)}", "a mapping of keys to values", value=value
            )
        return value

    def known_keys(self, data: dict[str, Any], prefix: str, allowed: Iterable[str], sep: str = ".") -> None:
        allowed = tuple(allowed)
        for key in data:
            if key not in allowed:
                full = f"{prefix}{sep}{key}" if prefix else str(key)
                raise self.fail(full, f"unknown key '{key}'{did_you_mean(key, allowed)}", ", ".join(allowed))

    # Sweeps.

    def sweepable(
        self, value: Any, key: str, check: Callable, *, forms: Sequence[str] = SWEEPS, bounds: Callable | None = None
    ) -> Any:
        """Check a value that may be a sweep: every listed value (or both bounds) must pass `check`.

        `bounds` checks the bounds of uniform/loguniform instead of `check` (free-form values).
        """
        kind = sweep_kind(value)
        if kind is None or kind not in forms:
            return self._check(check, value, key)
        if set(value) != {kind}:
            extra = ", ".join(sorted(str(k) for k in value if k != kind))
            raise self.fail(key, f"a {kind} mapping may hold only '{kind}', found {extra}", SWEEP_FORMS[kind])
        items = value[kind]
        sub = f"{key}.{kind}"
        if kind not in CONTINUOUS:
            if not isinstance(items, list) or not items:
                raise self.fail(
                    sub, f"{kind} must list at least one value", "a non-empty list, e.g. [0, 0.5]", value=items
                )
            return {kind: [self._check(check, item, f"{sub}[{i}]") for i, item in enumerate(items)]}
        if bounds is None and not getattr(check, "continuous", False):
            raise self.fail(
                key, f"{kind} samples real numbers, which this key does not take", "grid_search or choice of its values"
            )
        if not isinstance(items, list) or len(items) != 2:
            raise self.fail(
                sub,
                f"{kind} takes two bounds [low, high], got {describe(items)}",
                "[low, high], e.g. [1.0e-5, 1.0e-3]",
                value=items,
            )
        low, high = (self._check(bounds or check, item, f"{sub}[{i}]") for i, item in enumerate(items))
        if kind == "loguniform" and low <= 0:
            raise self.fail(
                f"{sub}[0]",
                f"loguniform needs bounds > 0, got {low!r}",
                "numbers > 0, e.g. [1.0e-5, 1.0e-3]",
                value=low,
            )
        if not low < high:
            raise self.fail(
                sub,
                f"the low bound {low!r} is not below the high bound {high!r}",
                "[low, high] with low < high",
                value=items,
            )
        return {kind: [low, high]}

    def free_form(self, value: Any, key: str) -> Any:
        """Check the sweeps nested anywhere in a free-form block."""
        if sweep_kind(value):
            return self.sweepable(value, key, Checker.free_form, bounds=Checker.number)
        if isinstance(value, dict):
            return {k: self.free_form(v, f"{key}.{k}") for k, v in value.items()}
        return value

    def not_swept(self, value: Any, key: str) -> Any:
        if sweep_kind(value):
            raise self.fail(key, "cannot be swept: it applies to the whole study", "a single value")
        return value

    def _check(self, check: Callable, value: Any, key: str) -> Any:
        return check(self, value, key)

    # Values.

    def number(
        self,
        value: Any,
        key: str,
        *,
        minimum: float | None = None,
        strict: bool = False,
        below: float | None = None,
        integer: bool = False,
    ) -> Any:
        kind = "an integer" if integer else "a number"
        bound = ""
        if minimum is not None:
            bound = f" {'>' if strict else '>='} {minimum:g}"
        allowed = f"{kind}{bound}"
        ok_type = isinstance(value, numbers.Integral) if integer else isinstance(value, numbers.Real)
        if isinstance(value, bool) or not ok_type:
            if integer and isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise self.fail(key, f"must be {kind}, got {describe(value)}", allowed, value=value)
        if value != value or (minimum is not None and (value <= minimum if strict else value < minimum)):
            raise self.fail(key, f"must be{bound}, got {value!r}", allowed, value=value)
        value = int(value) if integer else float(value)
        if below is not None and value >= below:
            low = "" if minimum is None else f"[{minimum:g}, "
            raise self.fail(
                key,
                f"must be below {below:g}, got {value!r}",
                f"{kind} in {low}{below:g})" if low else f"{kind} < {below:g}",
                value=value,
            )
        return value

    def string(self, value: Any, key: str, choices: Iterable[str] | None = None) -> str:
        choices = tuple(choices) if choices is not None else None
        allowed = ", ".join(choices) if choices else "a string"
        expected = f"one of {allowed}" if choices else "a non-empty string"
        if not isinstance(value, str) or not value:
            raise self.fail(
                key, f"must be a non-empty string, got {describe(value)}", allowed, expected=expected, value=value
            )
        if choices is not None and value not in choices:
            hint = did_you_mean(value, choices)
            raise self.fail(key, f"unknown value '{value}'{hint}", allowed, expected=expected, value=value)
        return value

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(
                key,
                f"must be true or false, got {describe(value)}",
                "true, false",
                expected="True or False",
                value=value,
            )
        return value
