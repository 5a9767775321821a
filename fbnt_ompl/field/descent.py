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

from fbnt_ompl.field.model import TimeField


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
                  should_stop: Callable[[], bool] | None = None) -> DescentResult:
    """Bidirectional descent for queries ``starts, goals [n, d]`` (metres); returns paths of every query.

    ``step`` is gamma in metres at unit speed; ``tol`` (default ``2 step``) the meeting distance;
    ``max_move`` (default ``2 step``) caps one move where the field's gradient is nearly zero.
    Unconverged queries get their two traces joined by a straight segment (the validator judges them).
    ``should_stop`` (e.g. an OMPL termination condition) is polled every 16 steps and ends the descent.
    """
    qs = np.array(starts, float, ndmin=2)
    qg = np.array(goals, float, ndmin=2)
    n = len(qs)
    tol = 2 * step if tol is None else tol
    max_move = 2 * step if max_move is None else max_move
    trace_s, trace_g = [[q.copy()] for q in qs], [[q.copy()] for q in qg]
    active = np.linalg.norm(qs - qg, axis=1) >= tol  # [n]
    steps = np.zeros(n, np.int64)
    for it in range(max_steps):
        if should_stop is not None and it % 16 == 0 and should_stop():
            break
        idx = np.flatnonzero(active)
        if len(idx) == 0:
            break
        _, gs, gg = model.both_grads(qs[idx], qg[idx])  # [m, d] each
        for q, g in ((qs, gs), (qg, gg)):
            g2 = (g**2).sum(1, keepdims=True) + 1e-12  # |grad T|^2 = 1 / S^2
            move = step * g / g2  # gamma S^2 grad T
            ln = np.linalg.norm(move, axis=1, keepdims=True)
            move *= np.minimum(1.0, max_move / np.maximum(ln, 1e-12))
            q[idx] -= move
        steps[idx] += 1
        for j, i in enumerate(idx):
            trace_s[i].append(qs[i].copy())
            trace_g[i].append(qg[i].copy())
        active[idx] = np.linalg.norm(qs[idx] - qg[idx], axis=1) >= tol
    converged = ~active
    paths = []
    for i in range(n):
        p = np.vstack(trace_s[i] + trace_g[i][::-1])
        keep = np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9]
        keep[-1] = True
        paths.append(p[keep])
    return DescentResult(paths, converged, steps)
