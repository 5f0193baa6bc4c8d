"""rl_tp: Terminal Prediction (A3C-TP) for Ray RLlib.

The package's public face: `with_terminal_prediction`, `tp_targets` and
`register_envs`. Importing it registers the project's environments with
gymnasium (`rl_tp/MiniPommerman-v0`), so env ids in configs resolve on every
worker, and silences a few known-harmless Ray/RLlib log messages
(rl_tp/_quiet.py).

The packages below it and what each may import: docs/layout.md, enforced by
tests/test_layout.py. The foundation modules (`rl_tp._seams`, `rl_tp._extras`,
`rl_tp.validation`) import nothing of rl_tp, and every other package may
import them.

May import: `rl_tp._quiet`, `rl_tp.envs`, `rl_tp.tp` and the foundation modules.
"""

from rl_tp import _quiet

_quiet.install()  # Before Ray logs anything in this process (see rl_tp/_quiet.py).

from rl_tp.envs import register_envs  # noqa: E402

register_envs()

__all__ = ["register_envs", "tp_targets", "with_terminal_prediction"]


def __getattr__(name: str):
    """`tp_targets` and `with_terminal_prediction`, imported on first use (PEP 562).

    Every Ray worker that unpickles one of rl_tp's classes imports this package first; the TP
    tracker's actor and the commands' argument checks need no RLlib, which `rl_tp.tp` imports
    (about 3 s of CPU and 300 MB a process).
    """
    if name in ("tp_targets", "with_terminal_prediction"):
        from rl_tp import tp

        return getattr(tp, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
