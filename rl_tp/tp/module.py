"""The TP head: one `Linear(latent_dim, 1)` + sigmoid on the shared trunk.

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


class TerminalPredictionModuleMixin:
    """Adds `tp_head` to a `DefaultPPOTorchRLModule` subclass (shared encoder required)."""

    def setup(self) -> None:
        super().setup()
        if not self.model_config.get("vf_share_layers", False):
            raise ValueError(
                "Terminal Prediction needs the shared trunk: set model_config['vf_share_layers']=True "
                "(rl_tp.with_terminal_prediction does this unless you set it to False)."
            )
        with torch.random.fork_rng(devices=[]):
            self.tp_head = torch.nn.Linear(self.catalog.latent_dims[0], 1)

    def _forward_train(self, batch: dict[str, Any], **kwargs) -> dict[str, Any]:
        output = super()._forward_train(batch, **kwargs)
        output[TP_PREDICTIONS] = self.predict_terminal(output[Columns.EMBEDDINGS])
        return output

    def predict_terminal(self, embeddings: torch.Tensor) -> torch.Tensor:
        """Closeness to the episode's end in [0, 1], one value per step."""
        return torch.sigmoid(self.tp_head(embeddings)).squeeze(-1)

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
