"""Starting or joining Ray, and telling the user how to reach the dashboard safely.

A local Ray binds its dashboard to 127.0.0.1 unless asked otherwise; Ray
2.61's token authentication stays as Ray configures it (on by default), and
the printed instructions say how to get the token and how to reach the
dashboard from another machine through an SSH tunnel instead of exposing it.
"""

from __future__ import annotations

import logging
import socket

import ray

from rl_tp._seams.ray_core import token_auth_enabled

LOOPBACK = "127.0.0.1"


def start_local_ray(dashboard_host: str = LOOPBACK, num_cpus: int | None = None, dashboard: bool = True) -> str | None:
    """Start a new local Ray with its dashboard and return the dashboard URL (None: started without it).

    `address="local"`: never attach to some other Ray already running on this
    machine (joining a cluster is what `--address` is for). `dashboard=False`
    (`rl-tp tune --no-dashboard`) leaves out the dashboard's six head processes,
    which cost a few CPU-seconds at every start and keep polling while a study
    runs: a CI machine or a shared one may rather spend them on the trials.
    """
    if not dashboard:
        ray.init(address="local", include_dashboard=False, num_cpus=num_cpus)
        return None
    context = ray.init(address="local", include_dashboard=True, dashboard_host=dashboard_host, num_cpus=num_cpus)
    return _url(context.dashboard_url)


def join_cluster(address: str) -> str:
    """Connect to an existing cluster and return its dashboard URL (may be empty)."""
    context = ray.init(address=address, logging_level=logging.WARNING)
    return _url(context.dashboard_url)


def _url(address: str | None) -> str:
    if not address:
        return ""
    return address if "://" in address else f"http://{address}"


def dashboard_instructions(url: str | None) -> list[str]:
    """Lines that tell the user how to open the dashboard and call its HTTP API (None: started without one)."""
    if url is None:
        return ["Ray dashboard: off (--no-dashboard)"]
    if not url:
        return [
            "Ray dashboard: not running on this cluster "
            "(start the head node with `ray start --head --include-dashboard=true`)"
        ]
    lines = [f"Ray dashboard: {url}"]
    host, _, port = url.split("://", 1)[-1].partition(":")
    port = port.split("/")[0] or "8265"
    if host not in (LOOPBACK, "localhost"):
        lines.append(
            f"  WARNING: the dashboard listens on {host}, not only on {LOOPBACK}; "
            "anyone who can reach it can try to control the cluster"
        )
    if token_auth_enabled():
        lines.append(
            "  token authentication is on: run `ray get-auth-token` on this machine "
            "and paste the token when the dashboard asks for it"
        )
        lines.append(f'  HTTP API: curl -H "Authorization: Bearer $(ray get-auth-token)" {url}/api/v0/actors')
    else:
        lines.append(f"  token authentication is off (RAY_AUTH_MODE=disabled); HTTP API: curl {url}/api/v0/actors")
    lines.append(
        f"  from another machine: ssh -N -L {port}:127.0.0.1:{port} {socket.gethostname()}, then open http://127.0.0.1:{port}"
    )
    return lines
