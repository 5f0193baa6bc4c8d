"""rl_tp: Terminal Prediction (A3C-TP) for Ray RLlib.

Importing the package registers its environments with gymnasium
(`rl_tp/MiniPommerman-v0`), so env ids in configs resolve on every worker.
"""

from rl_tp.envs import register_envs
from rl_tp.tp import tp_targets, with_terminal_prediction

register_envs()

__all__ = ["register_envs", "tp_targets", "with_terminal_prediction"]
