"""The one error the analysis commands report: a path and what is wrong with it.

Bad input (a folder that holds no study, a checkpoint that is not one) must
read as one line naming the path, never as a traceback, so the CLIs catch
`AnalysisError` and print `error: PATH: problem`.
"""

from __future__ import annotations

from pathlib import Path


class AnalysisError(Exception):
    """Input the analysis cannot use; `str()` is the one-line message."""

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")

    def one_line(self) -> str:
        return f"error: {self.path}: {self.problem}"
