"""A3C and A3C-TP: the paper's asynchronous advantage actor-critic on RLlib's new API stack.

Importing this package teaches `rl_tp.with_terminal_prediction` about
`A3CConfig`, so A3C-TP reuses the exact TP head, targets, tracker and loss of
`rl_tp.tp`.

May import: as `rl_tp.algorithms`, `rl_tp.tp`, `rl_tp.models` and the foundation modules.
"""

from rl_tp.algorithms.a3c.algorithm import A3C
from rl_tp.algorithms.a3c.config import A3CConfig
from rl_tp.algorithms.a3c.env_runner import A3CEnvRunner
from rl_tp.algorithms.a3c.learner import A3CTorchLearner, TPA3CTorchLearner
from rl_tp.tp.config import register_tp_algorithm
from rl_tp.tp.module import TPPPOTorchRLModule

register_tp_algorithm(A3CConfig, TPA3CTorchLearner, TPPPOTorchRLModule)

__all__ = ["A3C", "A3CConfig", "A3CEnvRunner", "A3CTorchLearner", "TPA3CTorchLearner"]
