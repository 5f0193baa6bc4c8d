"""The A3C-TP authors' weight initialisation, for the presets that reproduce their code.

Their continuous-control network starts from Glorot-uniform weights and zero biases
in every conv and linear layer, the conv weights then multiplied by LeakyReLU's gain;
each head's weights are then drawn anew from a normal distribution with every output
unit's weight vector rescaled to a fixed norm (0.01 for the policy, 1.0 for the value
and TP heads), so the policy starts near-uniform and the value and TP heads start
with unit-scale outputs. PyTorch's default initialisation (what every other preset
uses) draws neither.
"""

from __future__ import annotations

import torch

LEAKY_RELU_GAIN = torch.nn.init.calculate_gain("leaky_relu")
"""The gain the authors scale their conv weights by: torch's `calculate_gain("leaky_relu")` (slope 0.01), 1.4141."""


def glorot_uniform_(layer: torch.nn.Module, gain: float = 1.0) -> None:
    """Glorot-uniform weights (fan-in plus fan-out, kernel sizes included) times `gain`; zero biases."""
    torch.nn.init.xavier_uniform_(layer.weight, gain=gain)
    if layer.bias is not None:
        torch.nn.init.zeros_(layer.bias)


@torch.no_grad()
def normalized_rows_(linear: torch.nn.Linear, norm: float) -> None:
    """Normal weights with each output unit's weight vector rescaled to length `norm`; zero bias."""
    weights = torch.randn_like(linear.weight)
    linear.weight.copy_(weights * (norm / weights.norm(dim=1, keepdim=True)))
    if linear.bias is not None:
        linear.bias.zero_()


def only_linear(module: torch.nn.Module) -> torch.nn.Linear:
    """The one `Linear` layer of a head built without hidden layers (`head_fcnet_hiddens=[]`)."""
    linears = [m for m in module.modules() if isinstance(m, torch.nn.Linear)]
    if len(linears) != 1:
        raise ValueError(f"expected a head of one linear layer, got {len(linears)} linear layers")
    return linears[0]
