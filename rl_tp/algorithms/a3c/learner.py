"""The A3C loss and the two halves of an A3C update: gradients on a worker, the step on the learner.

`A3CTorchLearner` is used twice per run. Each EnvRunner builds one to turn
its own `t_max`-step rollout into gradients (`compute_gradients_from_episodes`,
keyed by parameter name), and the driver holds the central one that applies
them, one worker's gradients at a time (`apply_named_gradients`). Both halves
run the same class, so the loss, the learner connector (n-step returns, TP
targets) and the optimizer settings cannot drift apart. `TPA3CTorchLearner`
adds the Terminal Prediction loss through the shared `rl_tp.tp` mixin.
On the hogwild path (`update_path="hogwild"`, `hogwild.py`) a worker's learner steps the
shared parameters itself (`update_shared_from_episodes`) and the central one only holds them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.learner.learner import Learner
from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from ray.rllib.utils.annotations import override
from ray.rllib.utils.metrics import NUM_ENV_STEPS_SAMPLED_LIFETIME
from ray.rllib.utils.typing import EpisodeType, ModuleID

from rl_tp._seams.rllib import (
    learner_connector,
    set_weights_seq_no,
    steps_without_scaler_or_scheduler,
    weights_seq_no,
)
from rl_tp.algorithms.a3c.hogwild import WorkerOptimizers, learner_optimizers
from rl_tp.algorithms.a3c.returns import value_targets
from rl_tp.tp.learner import TerminalPredictionLearnerMixin

NamedGradients = dict[str, np.ndarray]


LOSS_REDUCTIONS = ("sum", "mean")
"""How `a3c_loss_terms` reduces the terms over a rollout's steps (`A3CConfig.training(loss_reduction=...)`)."""


def a3c_loss_terms(
    logp: torch.Tensor,
    entropy: torch.Tensor,
    values: torch.Tensor,
    value_targets: torch.Tensor,
    mask: torch.Tensor,
    *,
    reduction: str = "sum",
    num_envs: int = 1,
) -> dict[str, torch.Tensor]:
    """The three A3C loss terms of one worker's rollout, reduced over its valid steps.

    With A_t = R_t - V(s_t) (held constant in the policy term, not normalised: the paper's A3C):

    reduction "sum" (the default, as the A3C-TP authors' code reduces it): each term is summed
    over the rollout's steps of each env and averaged over the `num_envs` (K) envs of a
    vectorised worker, so K does not change the balance between the terms:
        policy  = -(1/K) sum_t log pi(a_t|s_t) * A_t
        value   =  (1/K) sum_t 0.5 * A_t^2
        entropy =  (1/K) sum_t H(pi(.|s_t))
    reduction "mean" (rl-tp up to session 8): each term is averaged over the valid steps:
        policy  = -mean(log pi * A),  value = mean(A^2),  entropy = mean(H)

    `advantage_mean` (a diagnostic) is the mean advantage under either reduction.
    """
    if reduction not in LOSS_REDUCTIONS:
        raise ValueError(f"A3C loss_reduction must be one of {LOSS_REDUCTIONS}, got {reduction!r}")
    mask = mask.to(values.dtype)
    num_valid = torch.clamp(mask.sum(), min=1.0)
    advantages = (value_targets - values).detach()
    squared_errors = torch.square(value_targets - values) * mask
    if reduction == "sum":
        divisor, value_term = float(num_envs), 0.5 * squared_errors.sum()
    else:
        divisor, value_term = num_valid, squared_errors.sum()
    return {
        "policy_loss": -(logp * advantages * mask).sum() / divisor,
        "vf_loss": value_term / divisor,
        "entropy": (entropy * mask).sum() / divisor,
        "advantage_mean": (advantages * mask).sum() / num_valid,
    }


class A3CTorchLearner(TorchLearner):
    """`L = policy + vf_loss_coeff * value - entropy_coeff * entropy` on one worker's rollout.

    The A3C-TP loss end to end, on a rollout of T <= t_max steps from each of a worker's K envs,
    with the default "sum" reduction (the authors' code) and `TPA3CTorchLearner`'s TP term:

        L = (1/K) sum_k [ sum_t ( -log pi(a_t|s_t) * A_t - entropy_coeff * H_t )
                          + vf_loss_coeff * sum_t 0.5 * A_t^2 ]
            + lambda_TP * mean_t (p_t - y_t)^2

    with A_t = R_t - V(s_t) (n-step returns, `returns.py`), entropy_coeff 0.01, vf_loss_coeff 0.5
    and lambda_TP 0.5 in the paper; the TP mean is over all K*T valid steps.
    `tests/a3c/test_vectorised.py::test_gradient_matches_the_papers_formula_by_hand` holds the
    gradients to this formula written out by hand (K = 1 and K > 1).
    """

    def configure_optimizers_for_module(self, module_id: ModuleID, config=None) -> None:
        params = self.get_parameters(self.module[module_id])
        # `foreach`: one multi-tensor step instead of a loop over the parameters, the same arithmetic
        # (bit for bit) at about half the driver's time per update; torch enables it by default on GPUs only.
        if config.optimizer == "rmsprop_shared":
            # Lives on the central learner only, so its statistics are shared by all workers.
            optimizer = torch.optim.RMSprop(
                params, alpha=config.rmsprop_alpha, eps=config.rmsprop_epsilon, foreach=True
            )
        else:
            optimizer = torch.optim.Adam(params, amsgrad=config.optimizer == "adam_amsgrad", foreach=True)
        self.register_optimizer(module_id=module_id, optimizer=optimizer, params=params, lr_or_lr_schedule=config.lr)
        # RLlib starts an lr schedule at its first value as a tensor, which the multi-tensor Adam and
        # RMSprop refuse ("lr as a Tensor is not supported"); a float is the same lr.
        for group in optimizer.param_groups:
            group["lr"] = float(group["lr"])

    def compute_loss_for_module(self, *, module_id: ModuleID, config, batch: dict[str, Any], fwd_out: dict[str, Any]):
        module = self.module[module_id].unwrapped()
        action_dist = module.get_train_action_dist_cls().from_logits(fwd_out[Columns.ACTION_DIST_INPUTS])
        values = module.compute_values(batch, embeddings=fwd_out.get(Columns.EMBEDDINGS))
        mask = batch[Columns.LOSS_MASK] if Columns.LOSS_MASK in batch else torch.ones_like(values, dtype=torch.bool)
        terms = a3c_loss_terms(
            logp=action_dist.logp(batch[Columns.ACTIONS]),
            entropy=action_dist.entropy(),
            values=values,
            value_targets=value_targets(batch, values),
            mask=mask,
            reduction=config.loss_reduction,
            num_envs=config.num_envs_per_env_runner,
        )
        self.metrics.log_dict({k: v.detach() for k, v in terms.items()}, key=module_id, window=1)
        return terms["policy_loss"] + config.vf_loss_coeff * terms["vf_loss"] - config.entropy_coeff * terms["entropy"]

    def tp_lambda_divisor(self, config) -> float:
        """lambda_TP (the paper's units) over the weight of the TP mean squared error in this loss.

        Under the "sum" reduction the loss is the paper's, so lambda_TP weighs the TP MSE as it
        stands (1). Under "mean" the policy term is a mean over the rollout's t_max steps instead of
        a sum, so the same balance needs lambda_TP / t_max (`rl_tp.tp.units`).
        """
        return 1.0 if config.loss_reduction == "sum" else float(config.t_max)

    def gradients_from_episodes(self, episodes: list[EpisodeType]) -> dict[torch.nn.Parameter, torch.Tensor]:
        """The (clipped) gradients of the A3C loss on `episodes`, by local parameter; the loss terms go to the metrics.

        The episodes are consumed: the learner connector elongates them in place.
        """
        batch = learner_connector(self)(
            rl_module=self.module, batch={}, episodes=episodes, shared_data={}, metrics=self.metrics
        )
        fwd_out = self.module.forward_train(batch)
        loss_per_module = self.compute_losses(fwd_out=fwd_out, batch=batch)
        for module_id, loss in loss_per_module.items():
            self.metrics.log_value((module_id, Learner.TOTAL_LOSS_KEY), loss.detach(), window=1)
        return self.postprocess_gradients(self.compute_gradients(loss_per_module))

    def compute_gradients_from_episodes(self, episodes: list[EpisodeType]) -> NamedGradients:
        """Worker side of the central path: the gradients of the A3C loss on `episodes`, by parameter name."""
        gradients = self.gradients_from_episodes(episodes)
        # A worker's update is this rollout's gradient: the once-per-update hooks (TP statistics) run here.
        self.after_gradient_based_update(timesteps={})
        return {
            name: gradients[param].detach().cpu().numpy()
            for name, param in self.named_parameters()
            if gradients.get(param) is not None
        }

    def update_shared_from_episodes(
        self, episodes: list[EpisodeType], optimizers: WorkerOptimizers, slot: int, env_steps: int
    ) -> int:
        """Worker side of the hogwild path: step the shared parameters with this rollout's gradients.

        Then the update is counted in the worker's `slot` and RLlib's once-per-update hooks run
        with the run's env steps so far (the lr schedule moves to its value there for the next
        step, as `apply_named_gradients` does on the central learner; TP's statistics close).
        Returns the weights version after this update.
        """
        gradients = self.gradients_from_episodes(episodes)
        if not optimizers.step(gradients, skip_non_finite=bool(self.config.torch_skip_nan_gradients)):
            self.after_gradient_based_update(timesteps={})  # Skipped: TP's statistics still close.
            return optimizers.shared.version()
        version, env_steps_lifetime = optimizers.shared.count(slot, env_steps)
        self.after_gradient_based_update(timesteps={NUM_ENV_STEPS_SAMPLED_LIFETIME: env_steps_lifetime})
        return version

    def report_metrics(self) -> dict[str, Any]:
        """Worker side: this learner's metrics since its last report, reduced for the driver to aggregate."""
        return self.metrics.reduce()

    def apply_named_gradients(self, named_gradients: NamedGradients, *, env_steps_sampled_lifetime: int) -> int:
        """Central side: one optimizer step with one worker's gradients; returns the new weights version.

        `env_steps_sampled_lifetime` is the run's env steps once this worker's rollout is
        counted. After the step it goes to RLlib's `after_gradient_based_update`, which moves
        an lr schedule (`lr=[[0, a], [t, b]]`) to its value there, for the next update: the
        order RLlib's own learners keep, so the update that takes the count to t leaves lr(t)
        for the next one. Without that call the schedule would never advance.
        """
        gradients = {}
        for name, param in self.named_parameters():
            # As `zero_grad(set_to_none=True)` on every optimizer: a parameter the worker sent
            # no gradient for is not stepped with a stale one.
            param.grad = None
            if name in named_gradients:
                gradients[param] = torch.tensor(named_gradients[name], device=self.device)
        self.apply_gradients(gradients)
        self.after_gradient_based_update(timesteps={NUM_ENV_STEPS_SAMPLED_LIFETIME: env_steps_sampled_lifetime})
        version = weights_seq_no(self) + 1
        set_weights_seq_no(self, version)  # RLlib's own count of updates, checkpointed with the learner.
        return version

    @override(TorchLearner)
    def apply_gradients(self, gradients_dict: dict[Any, torch.Tensor]) -> None:
        """RLlib's optimizer step, with its nan/inf handling run only where some gradient is not finite.

        RLlib's `TorchLearner.apply_gradients` checks every gradient for nan/inf twice, one
        `isfinite(...).all()` per parameter tensor each time (as it sets the gradients, and again
        before each optimizer steps): 3.5 of the central learner's 6.4 ms of CPU per update on
        `paper_bipedal`'s 18 tensors (benchmarks/RESULTS.md, session 25), for a case a healthy run
        never meets. Here the gradients are set (a torch learner's parameter references are the
        parameters, `get_param_ref`), one fused norm over every gradient the optimizers hold (0.2 ms)
        says whether all their elements are finite, and if so each optimizer steps: what RLlib's
        method does with finite gradients. A nan or inf (or a norm that overflows on huge finite
        values), AMP's grad scalers or torch lr schedulers: RLlib's own method, unchanged.
        """
        if not steps_without_scaler_or_scheduler(self):
            super().apply_gradients(gradients_dict)
            return
        for param, grad in gradients_dict.items():
            param.grad = grad
        optimizers = list(learner_optimizers(self))
        grads = [p.grad for o in optimizers for group in o.param_groups for p in group["params"] if p.grad is not None]
        if grads and not torch.isfinite(torch.nn.utils.get_total_norm(grads)):
            super().apply_gradients(gradients_dict)
            return
        for optimizer in optimizers:
            optimizer.step()

    @override(Learner)
    def after_gradient_based_update(self, *, timesteps: dict[str, Any]) -> None:
        """RLlib's part (step the lr schedules, log `<optimizer>_learning_rate`) only where an optimizer steps.

        A central-path worker's learner calls this after each rollout's gradients, for the TP
        statistics, with no env-step count (`timesteps={}`): it never steps an optimizer, so its lr
        is never applied, and RLlib's part would pin it at the schedule's first value and report
        that as the lr. The central learner, and a hogwild worker's learner after its step of the
        shared parameters, pass the count and run it.
        """
        if NUM_ENV_STEPS_SAMPLED_LIFETIME in timesteps:
            super().after_gradient_based_update(timesteps=timesteps)

    def named_parameters(self) -> list[tuple[str, torch.nn.Parameter]]:
        """`(module_id/param_name, param)` for every parameter of every module."""
        return [
            (f"{module_id}/{name}", param)
            for module_id in self.module.keys()
            for name, param in self.module[module_id].named_parameters()
        ]

    @property
    def weights_version(self) -> int:
        """How many updates these weights have received (checkpointed with the learner)."""
        return weights_seq_no(self)


class TPA3CTorchLearner(TerminalPredictionLearnerMixin, A3CTorchLearner):
    """A3C-TP: the A3C loss plus `tp_coeff * L_TP` from `rl_tp.tp`.

    A worker's learner logs the TP diagnostics of its latest update only when it reports its
    metrics (every `metrics_report_interval_s`), not after every update: logged with window 1,
    the updates in between would be overwritten unread. The correlation window still takes
    every update.
    """

    log_tp_diagnostics_every_update = False

    def report_metrics(self) -> dict[str, Any]:
        self.log_tp_diagnostics()
        return super().report_metrics()
