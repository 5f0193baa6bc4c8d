"""The TP options, declared once: defaults, allowed values and which may be swept.

`TPOptions` is the spec both entry points check against: the study file's
`tp:` section (`rl_tp.study.schema`, keys `tp.coeff`, ...) and
`with_terminal_prediction(config, tp_coeff, clip=..., ...)` (keys `tp_coeff`,
`tp_clip`, ..., the names they travel under in `learner_config_dict`). The
estimators check their own arguments with the same specs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from typing import Any

from rl_tp.validation import GRID, Boolean, Checker, Number, Text, option

ESTIMATORS = ("mean", "ema")
SIGMOID, LINEAR = "sigmoid", "linear"
TP_HEADS = (SIGMOID, LINEAR)
"""The TP head's output: the paper's sigmoid, or the authors' continuous-control code's linear (no activation)."""
TP_HEAD_KEY = "tp_head"
"""The model-config key the TP module reads its head from (the module, not the learner, applies it)."""


@dataclasses.dataclass(frozen=True)
class TPOptions:
    """lambda_TP, how N (the typical episode length) is estimated, the head's output. Each may be swept in a study."""

    coeff: Any = option(0.5, Number(minimum=0), sweep=True)
    clip: Any = option(True, Boolean(), sweep=True)
    estimator: Any = option("mean", Text(ESTIMATORS), sweep=True)
    window: Any = option(100, Number(minimum=1, integer=True), sweep=True)
    ema_decay: Any = option(0.99, Number(minimum=0, below=1), sweep=True)
    head: Any = option(SIGMOID, Text(TP_HEADS), sweep=True)


API_PREFIX = "tp"
API_SEP = "_"
API_SWEEPABLE = ("coeff",)
"""In the Python API only `tp_coeff` may be a Tune `grid_search` (other sweeps belong in Tune's param space)."""


def check_tp_options(
    values: dict[str, Any], checker: Checker | None = None, prefix: str = "tp", **section: Any
) -> dict[str, Any]:
    """Checked TP options by short name (`coeff`, `clip`, ...), defaults filled in.

    Without `checker` these are the Python API's rules (raising `OptionError`).
    """
    if checker is None:
        checker = Checker()
        section = {"sep": API_SEP, "sweep": API_SWEEPABLE, "forms": (GRID,), **section}
        prefix = API_PREFIX
    return checker.section(TPOptions, values, prefix, **section)


def check_tp_option(name: str, value: Any) -> Any:
    """One TP option checked by the Python API's rules (for the estimators' own arguments)."""
    return check_tp_options({name: value})[name]


def tp_option_names() -> Iterable[str]:
    return tuple(f.name for f in dataclasses.fields(TPOptions))
