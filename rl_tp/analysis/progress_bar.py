"""A one-line progress bar on stderr, for the analysis steps that take minutes (the probe's roll-outs and fits).

Playing fifty episodes of a board game or fitting a network on a busy
machine can take minutes, and a command silent for that long looks hung. On
a terminal the bar redraws in place (at most every `REDRAW_S`); elsewhere (a
log file, a test's captured stderr) it writes one line when the step ends,
so a log keeps what was done and how long it took without a line per update.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

REDRAW_S = 0.2
WIDTH = 24


class ProgressBar:
    """`label [#####.....] done/total note`, `done` counted by `update`; `close` ends the line."""

    def __init__(self, label: str, total: int, stream: TextIO | None = None) -> None:
        self.label = label
        self.total = max(1, total)
        self.stream = stream if stream is not None else sys.stderr
        self.done = 0
        self.note = ""
        self._started = time.perf_counter()
        self._drawn_at = -float("inf")
        self._live = bool(getattr(self.stream, "isatty", lambda: False)())

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def update(self, done: int, note: str = "") -> None:
        """Set the count (and a short note, e.g. the loss) and redraw when the last drawing is old enough."""
        self.done, self.note = done, note
        now = time.perf_counter()
        if self._live and now - self._drawn_at >= REDRAW_S:
            self._drawn_at = now
            self.stream.write("\r" + self._line())
            self.stream.flush()

    def close(self, note: str | None = None) -> None:
        """The final line, with the time taken."""
        if note is not None:
            self.note = note
        self.stream.write(("\r" if self._live else "") + self._line(final=True) + "\n")
        self.stream.flush()

    def _line(self, final: bool = False) -> str:
        filled = round(WIDTH * min(self.done, self.total) / self.total)
        bar = "#" * filled + "." * (WIDTH - filled)
        note = f" {self.note}" if self.note else ""
        took = f" ({time.perf_counter() - self._started:.1f} s)" if final else ""
        return f"{self.label} [{bar}] {self.done}/{self.total}{note}{took}"
