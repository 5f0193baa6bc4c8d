"""The A3C-TP authors' Gaussian for Box actions, held to its formulas written out by hand, and how it is chosen."""

import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from ray.rllib.core.distribution.torch.torch_distribution import TorchDiagGaussian

from rl_tp.models import PaperBipedalCatalog
from rl_tp.models.box_policy import BoxPolicyCatalog, SoftplusVarianceGaussian
from rl_tp.tp.module import TPPPOTorchRLModule

ACTIONS = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)


def hand_mean_and_variance(logits: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """softsign(x) = x / (1 + |x|); softplus(x) = log(1 + e^x); variance floor 1e-5."""
    mean_logits, spread_logits = logits[..., :4], logits[..., 4:]
    return mean_logits / (1 + mean_logits.abs()), torch.log1p(torch.exp(spread_logits)) + 1e-5


def hand_log_likelihood(action: torch.Tensor, mean: torch.Tensor, variance: torch.Tensor) -> torch.Tensor:
    """sum_d [ -(a - mu)^2 / (2 var) - 0.5 log(2 pi var) ]."""
    return (-((action - mean) ** 2) / (2 * variance) - 0.5 * torch.log(2 * math.pi * variance)).sum(-1)


def hand_entropy(variance: torch.Tensor) -> torch.Tensor:
    """sum_d 0.5 * (log(2 pi var) + 1), as the authors write it."""
    return (0.5 * (torch.log(2 * math.pi * variance) + 1)).sum(-1)


@pytest.fixture
def logits():
    torch.manual_seed(0)
    return (torch.randn(5, 8, dtype=torch.float64) * 2).requires_grad_()


def test_mean_and_variance_are_softsign_and_softplus(logits):
    dist = SoftplusVarianceGaussian.from_logits(logits)
    mean, variance = hand_mean_and_variance(logits)
    torch.testing.assert_close(dist.loc, mean)
    torch.testing.assert_close(dist.variance, variance)
    assert dist.loc.abs().max() < 1 and dist.variance.min() >= 1e-5
    # A spread logit of -50 leaves the floor: the variance never reaches zero.
    floor = SoftplusVarianceGaussian.from_logits(torch.tensor([[0.0] * 4 + [-50.0] * 4]))
    torch.testing.assert_close(floor.variance, torch.full((1, 4), 1e-5))


def test_log_likelihood_and_its_gradient_match_the_formula(logits):
    action = torch.tensor(np.random.default_rng(1).uniform(-1.5, 1.5, (5, 4)))
    logp = SoftplusVarianceGaussian.from_logits(logits).logp(action)
    expected = hand_log_likelihood(action, *hand_mean_and_variance(logits))
    torch.testing.assert_close(logp, expected)
    (grad,) = torch.autograd.grad(logp.sum(), logits)
    (expected_grad,) = torch.autograd.grad(expected.sum(), logits)
    torch.testing.assert_close(grad, expected_grad)
    # The gradient by hand, for the mean logits: d logp / d l_mu = (a - mu) / var * softsign'(l_mu).
    mean, variance = hand_mean_and_variance(logits.detach())
    softsign_slope = 1 / (1 + logits.detach()[:, :4].abs()) ** 2
    torch.testing.assert_close(grad[:, :4], (action - mean) / variance * softsign_slope)


def test_entropy_and_its_gradient_match_the_formula(logits):
    entropy = SoftplusVarianceGaussian.from_logits(logits).entropy()
    _, variance = hand_mean_and_variance(logits)
    expected = hand_entropy(variance)
    torch.testing.assert_close(entropy, expected)
    (grad,) = torch.autograd.grad(entropy.sum(), logits)
    # By hand: dH/d l_sigma = 0.5 / var * sigmoid(l_sigma); the mean logits do not enter.
    spread_logits = logits.detach()[:, 4:]
    torch.testing.assert_close(grad[:, 4:], 0.5 / variance.detach() * torch.sigmoid(spread_logits))
    assert torch.count_nonzero(grad[:, :4]) == 0


def test_samples_are_mean_plus_sqrt_variance_times_noise():
    logits = torch.tensor([[0.5, -0.5, 2.0, 0.0, 1.0, 0.0, -1.0, 3.0]])
    dist = SoftplusVarianceGaussian.from_logits(logits)
    torch.manual_seed(3)
    samples = torch.stack([dist.sample() for _ in range(20_000)])
    torch.testing.assert_close(samples.mean(0), dist.loc, atol=0.03, rtol=0)
    torch.testing.assert_close(samples.var(0), dist.variance, atol=0.05, rtol=0.03)
    assert torch.equal(dist.to_deterministic().sample(), dist.loc)


def build(catalog_class, box_policy=None):
    model_config = {"vf_share_layers": True, "head_fcnet_hiddens": []}
    if box_policy is not None:
        model_config["box_policy"] = box_policy
    return TPPPOTorchRLModule(
        observation_space=gym.spaces.Box(-10.0, 10.0, (24,), np.float32),
        action_space=ACTIONS,
        model_config=model_config,
        catalog_class=catalog_class,
    )


@pytest.mark.parametrize("catalog_class", [BoxPolicyCatalog, PaperBipedalCatalog])
def test_the_model_config_picks_the_box_policy(catalog_class):
    assert build(catalog_class).get_train_action_dist_cls() is TorchDiagGaussian
    module = build(catalog_class, "softplus_variance")
    for dist_class in (
        module.get_train_action_dist_cls(),
        module.get_exploration_action_dist_cls(),
        module.get_inference_action_dist_cls(),
    ):
        assert dist_class is SoftplusVarianceGaussian
    # The same pi head (one linear layer, 4 means and 4 spreads), and no log-std clamp on the spreads.
    assert module.pi.net.mlp[0].out_features == 8
    assert not getattr(module.pi, "clip_log_std", False)


def test_discrete_actions_ignore_the_box_policy():
    module = TPPPOTorchRLModule(
        observation_space=gym.spaces.Box(-1.0, 1.0, (4,), np.float32),
        action_space=gym.spaces.Discrete(2),
        model_config={"vf_share_layers": True, "box_policy": "softplus_variance"},
        catalog_class=BoxPolicyCatalog,
    )
    assert module.get_train_action_dist_cls().__name__ == "TorchCategorical"


def test_an_unknown_box_policy_is_refused_by_name():
    with pytest.raises(ValueError, match=r"box_policy must be one of \['diag_gaussian', 'softplus_variance'\]"):
        build(BoxPolicyCatalog, "beta")
