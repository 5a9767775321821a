"""Connecting to Ray: a cluster by address (checked before Ray's own minutes of retries) or a local Ray of its own.

Used by the sweeps (:mod:`fbnt_ompl.sweep.run`) and by data-parallel training (:mod:`fbnt_ompl.train.parallel`).
"""

from __future__ import annotations

import logging
import os
from typing import Optional

from fbnt_ompl.core.errors import InputError


def start_ray(address: Optional[str], cpus: Optional[int], what: str = "the sweep"):
    """``ray`` connected to the cluster at ``address`` (default ``RAY_ADDRESS``), else to a new local Ray with
    ``cpus`` CPUs (default: the machine's cores). ``what`` names the caller in the error when Ray is missing."""
    try:
        import ray
    except ImportError:
        raise InputError(f"{what} runs on Ray, which is not installed: pip install 'fbnt_ompl[ray]'") from None
    address = address or os.environ.get("RAY_ADDRESS") or None
    os.environ.setdefault("OMP_NUM_THREADS", "1")  # local workers inherit it: one thread per task
    if address:
        check_reachable(address)
        try:
            ray.init(address=address, logging_level=logging.WARNING, log_to_driver=False)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise InputError(f"--address {address}: cannot connect to a Ray cluster ({str(exc).splitlines()[0]})") from None
    else:
        # "local": a Ray of its own even where `ray start` left a cluster running (plain ray.init() would join it)
        ray.init(address="local", num_cpus=cpus or os.cpu_count() or 1, include_dashboard=False,
                 logging_level=logging.WARNING, log_to_driver=False)
    return ray


def check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """A ``HOST:PORT`` address that takes no connection is an error now (Ray itself retries for minutes)."""
    import socket

    if "://" in address or address == "auto" or ":" not in address:
        return
    host, _, port = address.rpartition(":")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s):
            pass
    except (OSError, ValueError) as exc:
        raise InputError(f"--address {address}: no Ray cluster answers there ({exc}); start one with "
                         "'ray start --head' or leave --address out for a local Ray") from None


def error_cause(exc: BaseException) -> str:
    """``Type: last line`` of a Ray task's error (its cause when Ray wraps it), for one-line reports."""
    cause = getattr(exc, "cause", None) or exc
    text = str(cause).strip().splitlines()
    return f"{type(cause).__name__}: {text[-1] if text else ''}"
