"""The TP head: one `Linear(latent_dim, 1)` on the shared trunk, then a sigmoid (or nothing).

The paper's head is linear -> sigmoid, in [0, 1] like its clipped targets. The
authors' continuous-control code removed the activation ("bug fix: activation on
the auxiliary task is removed") and regresses the unclipped i/N with the linear
output: the model config's `tp_head` ("sigmoid", the default, or "linear"; set by
`with_terminal_prediction(..., head=...)`) picks one. A catalog with a
`build_tp_head()` method builds the linear layer (a preset's own initialisation);
otherwise it is `torch.nn.Linear` with PyTorch's default.

`TerminalPredictionModuleMixin` extends RLlib's default actor-critic modules
(MLP, CNN and LSTM encoders alike) without touching their policy or value
paths: `forward_train` adds `tp_predictions`, inference and exploration
forwards are unchanged, and the head is listed as a non-inference attribute so
EnvRunners' inference-only copies do not carry it. The head's weights are
drawn from a forked RNG, so adding it does not change the random stream that
initialises or drives the rest of the module: with `tp_coeff = 0` the run is
the base algorithm.
"""

from __future__ import annotations

from typing import Any

import torch
from ray.rllib.algorithms.appo.torch.default_appo_torch_rl_module import DefaultAPPOTorchRLModule
from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import DefaultPPOTorchRLModule
from ray.rllib.core.columns import Columns

from rl_tp.tp.columns import TP_PREDICTIONS
from rl_tp.tp.options import SIGMOID, TP_HEAD_KEY, check_tp_option


class TerminalPredictionModuleMixin:
    """Adds `tp_head` to a `DefaultPPOTorchRLModule` subclass (shared encoder required)."""

    def setup(self) -> None:
        super().setup()
        if not self.model_config.get("vf_share_layers", False):
            raise ValueError(
                "Terminal Prediction needs the shared trunk: set model_config['vf_share_layers']=True "
                "(rl_tp.with_terminal_prediction does this unless you set it to False)."
            )
        self.tp_head_activation = check_tp_option("head", self.model_config.get(TP_HEAD_KEY, SIGMOID))
        build_tp_head = getattr(self.catalog, "build_tp_head", None)
        with torch.random.fork_rng(devices=[]):
            self.tp_head = build_tp_head() if build_tp_head else torch.nn.Linear(self.catalog.latent_dims[0], 1)

    def _forward_train(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        output = super()._forward_train(batch, **kwargs)
        output[TP_PREDICTIONS] = self.predict_terminal(output[Columns.EMBEDDINGS])
        return output

    def predict_terminal(self, embeddings: torch.Tensor) -> torch.Tensor:
        """Closeness to the episode's end (in [0, 1] with the sigmoid head), one value per step."""
        prediction = self.tp_head(embeddings).squeeze(-1)
        return torch.sigmoid(prediction) if self.tp_head_activation == SIGMOID else prediction

    def get_non_inference_attributes(self) -> list[str]:
        return super().get_non_inference_attributes() + ["tp_head"]


class TPPPOTorchRLModule(TerminalPredictionModuleMixin, DefaultPPOTorchRLModule):
    """PPO's and IMPALA's default module with a TP head."""


class TPAPPOTorchRLModule(TerminalPredictionModuleMixin, DefaultAPPOTorchRLModule):
    """APPO's default module with a TP head."""


def with_tp_head(module_class: type) -> type:
    """Return `module_class` extended with the TP head (itself if it already has one)."""
    if issubclass(module_class, TerminalPredictionModuleMixin):
        return module_class
    if not issubclass(module_class, DefaultPPOTorchRLModule):
        raise ValueError(
            f"Terminal Prediction extends RLlib's default actor-critic modules; {module_class.__name__} "
            "is not a subclass of DefaultPPOTorchRLModule"
        )
    return type(f"TP{module_class.__name__}", (TerminalPredictionModuleMixin, module_class), {})
