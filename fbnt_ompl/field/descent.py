"""Path extraction by bidirectional descent of the time field (paper eq. 9), many queries at once.

Start and goal move together: ``qs <- qs - gamma S^2(qs) grad_qs T(qs, qg)`` and the same for ``qg``,
with ``S = 1 / |grad T|``, so each end moves ``gamma S`` metres per step (slower near obstacles).
A query stops when its two ends are closer than ``tol``; its path is the start's trace followed by
the reversed goal's trace, ending exactly at the query's start and goal. Nothing but the field
moves the points; the only post-processing drops waypoints closer than ``1e-9`` m to the previous one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from fbnt_ompl.field.fast import FastField
from fbnt_ompl.field.model import TimeField


CHUNK = 64
"""Descent steps per compiled call; the stop condition is polled between calls."""


@dataclass
class DescentResult:
    """Paths and how each query ended."""

    paths: list
    """One path ``[n_i, d]`` per query, from its start to its goal (in metres)."""
    converged: np.ndarray
    """``[n]`` bool: the two ends met within ``tol``."""
    steps: np.ndarray
    """``[n]`` int: descent steps taken."""


def extract_paths(model: TimeField, starts: np.ndarray, goals: np.ndarray, step: float = 0.03,
                  tol: float | None = None, max_steps: int = 1500, max_move: float | None = None,
                  should_stop: Callable[[], bool] | None = None, patience: int = 300) -> DescentResult:
    """Bidirectional descent for queries ``starts, goals [n, d]`` (metres); returns paths of every query.

    ``step`` is gamma in metres at unit speed; ``tol`` (default ``2 step``) the meeting distance;
    ``max_move`` (default ``2 step``) caps one move where the field's gradient is nearly zero.
    Unconverged queries get their two traces joined by a straight segment (the validator judges them).
    A query whose two ends have not come ``step`` closer for ``patience`` steps is stopped as stalled
    (not converged); it would not have met within the budget either, and it costs less planning time.
    ``should_stop`` (e.g. an OMPL termination condition) is polled every :data:`CHUNK` steps and ends the
    descent. The steps run compiled (:class:`~fbnt_ompl.field.fast.FastField`); ``model`` may be either.
    """
    fast = model if isinstance(model, FastField) else FastField(model)  # compiled steps, same values
    qs = np.array(starts, float, ndmin=2)
    qg = np.array(goals, float, ndmin=2)
    n = len(qs)
    tol = 2 * step if tol is None else tol
    max_move = 2 * step if max_move is None else max_move
    trace_s, trace_g = [[q[None].copy()] for q in qs], [[q[None].copy()] for q in qg]
    active = np.linalg.norm(qs - qg, axis=1) >= tol  # [n]
    steps = np.zeros(n, np.int64)
    best = np.linalg.norm(qs - qg, axis=1)  # [n] closest the two ends have come
    since = np.zeros(n, np.int64)  # [n] steps without progress
    done = 0
    while done < max_steps and active.any():
        if should_stop is not None and should_stop():
            break
        chunk = min(CHUNK, max_steps - done)
        new_s, new_g = fast.descend(qs, qg, active, steps, best, since, patience, chunk, step, tol, max_move)
        for i in range(n):
            if len(new_s[i]):
                trace_s[i].append(new_s[i])
                trace_g[i].append(new_g[i])
        done += chunk
    converged = np.linalg.norm(qs - qg, axis=1) < tol  # stalled queries are inactive but not converged
    paths = []
    for i in range(n):
        p = np.vstack(trace_s[i] + [t[::-1] for t in trace_g[i][::-1]])
        keep = np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9]
        keep[-1] = True
        paths.append(p[keep])
    return DescentResult(paths, converged, steps)
