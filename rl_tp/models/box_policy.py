"""The policy for Box actions: RLlib's diagonal Gaussian, or the A3C-TP authors' variance-headed one.

RLlib's `TorchDiagGaussian` reads the pi head's 2*D outputs as a mean and a log
standard deviation. The authors' continuous A3C-TP reads the same 2*D outputs as

    mean     = softsign(l_mu)            (in (-1, 1), the action range)
    variance = softplus(l_sigma) + 1e-5

and samples `mean + sqrt(variance) * eps`: a diagonal Gaussian whose spread head is
a variance, bounded away from zero, that grows only linearly with its input (a log std
grows exponentially). Its log-likelihood and entropy are the Gaussian's with that
variance, summed over the D dimensions. (The authors' code takes
`log(density + 1e-6)` per dimension; rl-tp takes the exact `log density`: the two
differ only where the density is below about 1e-5, i.e. for actions many standard
deviations from the mean.)

The choice is the model-config key `box_policy`, beside RLlib's own `free_log_std`:
`config.rl_module(model_config={"box_policy": "softplus_variance"})`. rl-tp's
catalogs honour it through `BoxPolicyCatalogMixin`: A3C's default module and every
network preset, on any algorithm. RLlib's own catalog (PPO, IMPALA or APPO without a
preset) knows no such key. Other action spaces ignore it.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from ray.rllib.algorithms.ppo.ppo_catalog import PPOCatalog
from ray.rllib.core.distribution.torch.torch_distribution import TorchDeterministic, TorchDistribution

BOX_POLICY_KEY = "box_policy"
DIAG_GAUSSIAN = "diag_gaussian"
SOFTPLUS_VARIANCE = "softplus_variance"
BOX_POLICIES = (DIAG_GAUSSIAN, SOFTPLUS_VARIANCE)
"""`diag_gaussian`: RLlib's (mean, log std; the default). `softplus_variance`: the A3C-TP authors'."""

VARIANCE_FLOOR = 1e-5


class SoftplusVarianceGaussian(TorchDistribution):
    """Diagonal Gaussian with mean `softsign(l_mu)` and variance `softplus(l_sigma) + 1e-5` (the authors')."""

    def __init__(self, loc: torch.Tensor, variance: torch.Tensor) -> None:
        self.loc = loc
        self.variance = variance
        super().__init__(loc=loc, scale=variance.sqrt())

    def _get_torch_distribution(self, loc: torch.Tensor, scale: torch.Tensor) -> torch.distributions.Distribution:
        return torch.distributions.Normal(loc, scale, validate_args=False)

    def logp(self, value: torch.Tensor, **kwargs) -> torch.Tensor:
        return super().logp(value).sum(-1)

    def entropy(self) -> torch.Tensor:
        return super().entropy().sum(-1)

    def kl(self, other: TorchDistribution) -> torch.Tensor:
        return super().kl(other).sum(-1)

    @staticmethod
    def required_input_dim(space: gym.Space, **kwargs) -> int:
        if not isinstance(space, gym.spaces.Box):
            raise ValueError(f"the {SOFTPLUS_VARIANCE} policy is for Box action spaces, got {space}")
        return 2 * int(np.prod(space.shape))

    @classmethod
    def from_logits(cls, logits: torch.Tensor, **kwargs) -> SoftplusVarianceGaussian:
        mean_logits, spread_logits = logits.chunk(2, dim=-1)
        mean = torch.nn.functional.softsign(mean_logits)  # The authors also clamp it to [-1, 1]: a no-op.
        return cls(loc=mean, variance=torch.nn.functional.softplus(spread_logits) + VARIANCE_FLOOR)

    def to_deterministic(self) -> TorchDeterministic:
        return TorchDeterministic(loc=self.loc)


def check_box_policy(value: str) -> str:
    """`value` if it is one of `BOX_POLICIES`; otherwise a one-line ValueError naming them."""
    if value not in BOX_POLICIES:
        raise ValueError(f"box_policy must be one of {list(BOX_POLICIES)}, got {value!r}")
    return value


class BoxPolicyCatalogMixin:
    """Picks the Box-action policy named by the model config's `box_policy` (RLlib's by default)."""

    def get_action_dist_cls(self, framework: str):
        choice = check_box_policy(self._model_config_dict.get(BOX_POLICY_KEY, DIAG_GAUSSIAN))
        if choice == SOFTPLUS_VARIANCE and isinstance(self.action_space, gym.spaces.Box):
            if framework != "torch":
                raise ValueError(f"the {SOFTPLUS_VARIANCE} policy is torch-only, got framework={framework!r}")
            return SoftplusVarianceGaussian
        return super().get_action_dist_cls(framework=framework)


class BoxPolicyCatalog(BoxPolicyCatalogMixin, PPOCatalog):
    """RLlib's actor-critic catalog (RLlib's default encoders) with the `box_policy` choice."""
