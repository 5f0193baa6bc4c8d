"""Ray core internals rl_tp needs and Ray has no public API for (see `rl_tp._seams`).

Imported by `rl_tp/_quiet.py` when `rl_tp` is: the module itself imports
nothing from Ray; each function imports what it uses.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

DEPRECATION_LOGGER = "ray._common.deprecation"
"""The logger of Ray's `Deprecated` notices (RLlib's catalogs trigger the `RLModule(config=...)` one).

Public API: none; Python logging filters attach to the emitting logger by name.
"""

CHECKPOINT_LOGGER = "ray.train._internal.storage"
"""The logger of Ray Train's per-checkpoint "Checkpoint successfully created at: ..." line (same reason)."""

PRINT_HANDLER = "ray_print_logs"
"""The name under which the driver's handler that prints forwarded worker output is registered."""

Printer = Callable[[dict[str, Any]], Any]
"""Prints one batch of forwarded worker output (`{"lines": [...], "pid": ..., ...}`)."""


def token_auth_enabled() -> bool:
    """Whether this Ray session requires the auth token for its dashboard and API.

    Public API: none; the `ray get-auth-token` command prints the token, but
    whether it is required is only answered by
    `ray._private.authentication.authentication_utils.is_token_auth_enabled`.
    """
    from ray._private.authentication.authentication_utils import is_token_auth_enabled

    return is_token_auth_enabled()


def wrap_worker_print_handler(wrap: Callable[[Printer], Printer]) -> bool:
    """Replace the driver's printer of forwarded worker output with `wrap(printer)`; False if Ray has none.

    Public API: none, other than `ray.init(log_to_driver=False)`, which drops
    every line. The printer is registered (as `PRINT_HANDLER`) on
    `ray._private.ray_logging.global_worker_stdstream_dispatcher`; it is swapped
    in place under the dispatcher's lock so no batch is printed twice or lost.
    A printer that `wrap` already returned is marked and left alone.
    """
    try:
        from ray._private.ray_logging import global_worker_stdstream_dispatcher as dispatcher
    except ImportError:
        return False
    wrapped = False
    with dispatcher._lock:
        for index, (name, handler) in enumerate(dispatcher.handlers):
            if name == PRINT_HANDLER and not getattr(handler, "rl_tp_wrapped", False):
                replacement = wrap(handler)
                replacement.rl_tp_wrapped = True
                dispatcher.handlers[index] = (name, replacement)
                wrapped = True
    return wrapped
