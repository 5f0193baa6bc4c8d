"""`paper_bipedal`: the A3C-TP authors' BipedalWalker network (their continuous A3C-TP code).

The 24 observation features are read as a length-24 sequence with one channel:
Conv1d(1->32, k3, pad 1), Conv1d(32->32, k3, pad 1), Conv1d(32->64, k2, pad 1),
Conv1d(64->64, k1), each followed by LeakyReLU(0.1). The kernel-2 layer with
padding 1 lengthens the sequence to 25, so the flattened output is 64 x 25 =
1600, then LSTM(128), whose state the A3C sampler carries from one rollout to
the next and zeroes when an episode ends. The heads read the LSTM's output.

The authors' initialisation comes with it (`rl_tp.models.init`): Glorot-uniform
conv weights times LeakyReLU's gain and zero biases, LSTM biases 0, each head's
output units drawn normal with weight vectors of length 0.01 (policy) or 1.0
(value, TP). Their policy (softsign mean, softplus variance) is a separate
choice, `box_policy="softplus_variance"` (`rl_tp.models.box_policy`), and so is
their linear TP head (`tp.head: linear`): with neither, the preset uses RLlib's
diagonal Gaussian and rl-tp's sigmoid TP head.

Until session 17 `paper_bipedal` was a two-layer reading of the paper's text
(Conv1d 32 k3 twice, ReLU, LSTM on 768 features; never trained here); it was
replaced rather than kept beside this one so that the name means the network the
paper's results came from.
"""

from __future__ import annotations

from rl_tp.models.catalog import PaperNetwork, PaperNetworkCatalog

BIPEDAL_CONV_CHANNELS = (32, 32, 64, 64)
BIPEDAL_KERNEL_SIZES = (3, 3, 2, 1)
BIPEDAL_PADDINGS = (1, 1, 1, 0)
BIPEDAL_LEAKY_RELU_SLOPE = 0.1


class PaperBipedalCatalog(PaperNetworkCatalog):
    """Conv1d(32,3), Conv1d(32,3), Conv1d(64,2), Conv1d(64,1), LeakyReLU(0.1), LSTM(128); the authors' init."""

    network = PaperNetwork(
        "paper_bipedal",
        BIPEDAL_CONV_CHANNELS,
        BIPEDAL_KERNEL_SIZES,
        input_rank=1,
        lstm=True,
        padding=BIPEDAL_PADDINGS,
        leaky_relu_slope=BIPEDAL_LEAKY_RELU_SLOPE,
        authors_init=True,
    )
