"""Names of the batch columns that Terminal Prediction adds.

They live in one place so the connector that writes them, the module that
predicts them and the loss that reads them cannot drift apart.
"""

TP_PREDICTIONS = "tp_predictions"
"""Output of the TP head (sigmoid, in [0, 1]), written by `forward_train`."""

TP_TARGETS = "tp_targets"
"""Target closeness to the episode's end, `min(1, i / N)`, written by the connector."""

TP_MASK = "tp_mask"
"""1.0 where the target is valid (N known), else 0.0, written by the connector."""
