"""Terminal Prediction (TP): the A3C-TP auxiliary task on RLlib's new API stack.

`with_terminal_prediction(config)` (`config`) adds TP to an IMPALA, APPO, PPO
or A3C config: the TP head on the module's trunk (`module`), the targets
`min(1, i / N)` as a learner connector piece (`targets`), the running mean
episode length N in a Ray actor per algorithm (`tracker`, `estimators`, fed by
`callbacks`), the loss (`learner`, `loss`), its options (`options`) and the
names of the batch columns it adds (`columns`).

TP is the bottom of the project's own code: algorithms, studies, recording,
analysis and commands use it, never the other way round.

May import: the foundation modules only.
"""

from rl_tp.tp.config import register_tp_algorithm, tp_options, with_terminal_prediction
from rl_tp.tp.targets import AddTerminalPredictionTargets, tp_targets

__all__ = [
    "AddTerminalPredictionTargets",
    "register_tp_algorithm",
    "tp_options",
    "tp_targets",
    "with_terminal_prediction",
]
