"""rl_tp: Terminal Prediction (A3C-TP) for Ray RLlib.

Importing the package registers its environments with gymnasium
(`rl_tp/MiniPommerman-v0`), so env ids in configs resolve on every worker, and
silences a few known-harmless Ray/RLlib log messages (rl_tp/_quiet.py).
"""

from rl_tp import _quiet

_quiet.install()  # Before Ray logs anything in this process (see rl_tp/_quiet.py).

from rl_tp.envs import register_envs  # noqa: E402
from rl_tp.tp import tp_targets, with_terminal_prediction  # noqa: E402

register_envs()

__all__ = ["register_envs", "tp_targets", "with_terminal_prediction"]
