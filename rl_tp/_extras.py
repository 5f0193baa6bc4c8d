"""Optional parts of rl-tp and the one-line error that names the extra a missing module belongs to.

`pip install rl-tp` installs what a study on gymnasium's classic-control tasks
needs; the rest is split into extras (see pyproject.toml). Code that needs an
extra calls `require("analysis")` (or imports through it) before the import,
so a missing package reads as one line naming the extra, not a traceback.

May import: nothing of rl_tp (a foundation module: every other package may use it).
"""

from __future__ import annotations

import importlib.util

EXTRAS: dict[str, tuple[str, ...]] = {
    "atari": ("ale_py", "cv2"),
    "box2d": ("Box2D", "pygame"),
    "pommerman": ("numba", "PIL"),
    "minatar": ("minatar",),
    "analysis": ("matplotlib", "PIL", "rliable"),
    "notebook": ("nbconvert", "nbclient", "nbformat", "ipykernel"),
    "bench": ("stable_baselines3",),
    "test": ("pytest",),
}
"""Extra -> the top-level modules it provides (only those the code imports)."""


class MissingExtra(ImportError):
    """A module of an rl-tp extra is not installed; `str()` is the one-line message."""

    def __init__(self, extra: str, module: str) -> None:
        self.extra = extra
        self.module = module
        super().__init__(
            f"this needs rl-tp's '{extra}' extra, which is not installed (no module named '{module}'): "
            f"pip install 'rl-tp[{extra}]' (in a checkout: .venv/bin/pip install -e '.[{extra}]')",
            name=module,
        )

    def one_line(self) -> str:
        return f"error: {self}"


def missing(extra: str) -> tuple[str, ...]:
    """The modules of `extra` that cannot be imported here."""
    return tuple(m for m in EXTRAS[extra] if importlib.util.find_spec(m) is None)


def require(extra: str) -> None:
    """Raise `MissingExtra` if any module of `extra` is not installed."""
    if extra not in EXTRAS:
        raise ValueError(f"unknown extra {extra!r}; allowed: {', '.join(EXTRAS)}")
    absent = missing(extra)
    if absent:
        raise MissingExtra(extra, absent[0])
