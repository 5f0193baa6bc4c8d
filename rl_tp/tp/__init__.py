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

_EXPORTS = {
    "register_tp_algorithm": "rl_tp.tp.config",
    "tp_options": "rl_tp.tp.config",
    "with_terminal_prediction": "rl_tp.tp.config",
    "AddTerminalPredictionTargets": "rl_tp.tp.targets",
    "tp_targets": "rl_tp.tp.targets",
}
"""Where each name below lives: imported on first use (PEP 562), so that a process that needs only the
tracker (its Ray actor) or the estimators does not import RLlib with the package."""

__all__ = [
    "AddTerminalPredictionTargets",
    "register_tp_algorithm",
    "tp_options",
    "tp_targets",
    "with_terminal_prediction",
]


def __getattr__(name: str):
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
