"""The one error type a study file can raise, formatted as a single line.

Every bad input is reported the same way, `error: FILE: KEY (line N):
message; allowed: ...`, so users (and tests) can rely on the format and the
CLI can exit with status 2 without a traceback.
"""

from __future__ import annotations


class StudyError(Exception):
    """A study file (or its command-line overrides) asks for something invalid."""

    def __init__(
        self,
        file: str,
        key: str | None,
        message: str,
        allowed: str | None = None,
        line: int | None = None,
    ) -> None:
        self.file = file
        self.key = key
        self.message = message
        self.allowed = allowed
        self.line = line
        super().__init__(self.one_line())

    def one_line(self) -> str:
        where = self.file
        if self.key:
            where += f": {self.key}"
            if self.line is not None:
                where += f" (line {self.line})"
        text = f"error: {where}: {self.message}"
        if self.allowed:
            text += f"; allowed: {self.allowed}"
        return " ".join(text.split())
