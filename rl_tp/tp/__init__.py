"""Terminal Prediction (TP): the A3C-TP auxiliary task on RLlib's new API stack."""

from rl_tp.tp.config import register_tp_algorithm, tp_options, with_terminal_prediction
from rl_tp.tp.targets import AddTerminalPredictionTargets, tp_targets

__all__ = [
    "AddTerminalPredictionTargets",
    "register_tp_algorithm",
    "tp_options",
    "tp_targets",
    "with_terminal_prediction",
]
