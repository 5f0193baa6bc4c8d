"""rl_tp: Terminal Prediction (A3C-TP) for Ray RLlib."""

from rl_tp.tp import tp_targets, with_terminal_prediction

__all__ = ["tp_targets", "with_terminal_prediction"]
