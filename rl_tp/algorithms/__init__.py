"""Algorithms the project adds to RLlib: A3C (and, through `with_terminal_prediction`, A3C-TP).

May import: `rl_tp.tp` (A3C-TP reuses its head, targets, tracker and loss), `rl_tp.models` (the catalog
that builds A3C's Box-action policy choice)
and the foundation modules.
"""

from rl_tp.algorithms.a3c import A3C, A3CConfig

__all__ = ["A3C", "A3CConfig"]
