"""lambda_TP in the paper's units, on any learner: the weight of the TP mean squared error in its loss.

The paper's `L_A3C + lambda_TP * L_TP` (lambda_TP = 0.5) is reduced as the
authors' code reduces it: on a rollout of t_max = 20 steps the A3C terms are
sums over the steps, `L_TP` is the mean over them. What lambda_TP buys is
therefore a balance per step: each step's squared TP error weighs lambda_TP / T
against each step's policy term. rl-tp takes lambda_TP in those units everywhere
(`tp_coeff`, a study file's `tp.coeff`) and each learner turns it into the
weight its own loss needs:

- A3C with the default "sum" reduction is the paper's loss: weight = lambda_TP.
- A3C with `loss_reduction="mean"`: its terms are means over the t_max steps,
  weight = lambda_TP / t_max.
- IMPALA, APPO and PPO (RLlib's losses are means over the batch): weight =
  lambda_TP / PAPER_T_MAX, the balance the paper's A3C had on its 20-step
  rollouts. lambda_TP 0.5 is a weight of 0.025 on the MSE.

A learner whose loss is reduced some other way says so by defining
`tp_lambda_divisor(config) -> float` (lambda_TP over the weight); A3C's does.
"""

from __future__ import annotations

from typing import Any

PAPER_T_MAX = 20
"""The rollout length of the paper's A3C: the number of steps its summed A3C terms run over."""


def tp_loss_weight(learner: Any, config: Any, lambda_tp: float) -> float:
    """The weight of the TP MSE in `learner`'s loss that gives lambda_TP's balance (see the module docstring)."""
    divisor = getattr(learner, "tp_lambda_divisor", None)
    return lambda_tp / (divisor(config) if divisor is not None else PAPER_T_MAX)
