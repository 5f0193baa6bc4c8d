"""Fixtures shared with tests/analysis: `make_study` writes a synthetic study folder."""

from tests.analysis.conftest import make_study  # noqa: F401  (re-exported: pytest finds fixtures in conftest.py)
