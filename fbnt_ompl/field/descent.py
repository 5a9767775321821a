"""Path extraction by bidirectional descent of the time field (paper eq. 9), many queries at once.

Start and goal move together: ``qs <- qs - gamma S^2(qs) grad_qs T(qs, qg)`` and the same for ``qg``,
with ``S = 1 / |grad T|``, so each end moves ``gamma S`` metres per step (slower near obstacles).
A query stops when its two ends are closer than ``tol``; its path is the start's trace followed by
the reversed goal's trace, ending exactly at the query's start and goal. Without the options below
nothing but the field moves the points; the only post-processing drops waypoints closer than
``1e-9`` m to the previous one.

Two switchable additions to eq. 9 (both on in :class:`~fbnt_ompl.planners.fbnt.FBNTPlanner`):

* :class:`ClearanceGuard`: each moved point is pushed back up the map's clearance gradient when its
  robot clearance falls below a small margin. The learnt field is smoother than the walls it models
  (its speed at contact is a few times the target), so unguarded descents clip corners; the guard
  removes the part of a step that enters the wall and keeps the part along it.
* ``fallback``: a query whose bidirectional descent stalls is descended again one-sided (only the
  start moves, then only the goal); the three descents get stuck in different spurious minima.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from fbnt_ompl.field.fast import FastField
from fbnt_ompl.field.model import TimeField
from fbnt_ompl.world import GridWorld


CHUNK = 64
"""Descent steps per compiled call; the stop condition is polled between calls."""


DEFAULT_GUARD = 0.03
"""Default clearance margin of :class:`ClearanceGuard` in metres."""


@dataclass(frozen=True)
class ClearanceGuard:
    """Robot clearance ``d_obs - r`` on a grid (metres) and the margin that moved points are pushed back to.

    Build it with :meth:`from_world`. The grid is the world's planning grid (cells at most r/2), whose
    distance agrees with the collision model to within half a cell.
    """

    clearance: np.ndarray
    """Robot clearance in metres at the cell centres, shape of the grid."""
    origin: np.ndarray
    """Lower corner of the grid in metres, ``[d]``."""
    resolution: float
    """Cell size in metres."""
    margin: float = DEFAULT_GUARD
    """Points whose clearance is below this (metres) are pushed up the clearance gradient to it."""

    @classmethod
    def from_world(cls, world: GridWorld, robot_radius: float, margin: float = DEFAULT_GUARD,
                   grid: GridWorld | None = None) -> "ClearanceGuard":
        """The guard of a robot of ``robot_radius`` metres in ``world`` (``grid``: its planning grid, if at hand)."""
        g = world.planning_grid(robot_radius) if grid is None else grid
        return cls(np.ascontiguousarray(g.signed_distance_grid - robot_radius, dtype=float),
                   np.asarray(g.origin, float), float(g.resolution), float(margin))

    def compiled_args(self, dim: int) -> tuple:
        """Arguments of the compiled descent: margin, flat grid, shape, strides, origin, cell size."""
        if self.clearance.ndim != dim:
            raise ValueError(f"clearance grid is {self.clearance.ndim}D but the points are {dim}D")
        shape = np.asarray(self.clearance.shape, np.int64)
        strides = np.asarray([int(np.prod(shape[a + 1:])) for a in range(dim)], np.int64)
        return (float(self.margin), self.clearance.reshape(-1), shape, strides, self.origin, self.resolution)


@dataclass
class DescentResult:
    """Paths and how each query ended."""

    paths: list
    """One path ``[n_i, d]`` per query, from its start to its goal (in metres)."""
    converged: np.ndarray
    """``[n]`` bool: the two ends met within ``tol``."""
    steps: np.ndarray
    """``[n]`` int: descent steps taken (all passes)."""
    traces: list | None = None
    """With ``keep_traces``: per query ``(ends_s, ends_g)``, two ``[m_i, d]`` arrays; row t is the pair at step t
    (of the pass that produced the path)."""
    mode: np.ndarray | None = None
    """``[n]`` int: the pass whose path is returned: 0 bidirectional, 1 start only, 2 goal only (see ``fallback``)."""


def _descent_pass(fast: FastField, qs: np.ndarray, qg: np.ndarray, mode: int, step: float, tol: float,
                  max_steps: int, max_move: float, should_stop, patience: int, guard) -> tuple:
    """One descent of queries ``qs, qg [n, d]`` (copied) with ``mode`` (which ends move).

    Returns the traces (per query, lists of ``[m, d]`` arrays for each end), converged ``[n]``, steps ``[n]``
    and whether ``should_stop`` ended it.
    """
    qs, qg = qs.copy(), qg.copy()
    n = len(qs)
    trace_s, trace_g = [[q[None].copy()] for q in qs], [[q[None].copy()] for q in qg]
    active = np.linalg.norm(qs - qg, axis=1) >= tol  # [n]
    moves = np.full(n, mode, np.int64)
    steps = np.zeros(n, np.int64)
    best = np.linalg.norm(qs - qg, axis=1)  # [n] closest the two ends have come
    since = np.zeros(n, np.int64)  # [n] steps without progress
    done, stopped = 0, False
    while done < max_steps and active.any():
        if should_stop is not None and should_stop():
            stopped = True
            break
        chunk = min(CHUNK, max_steps - done)
        new_s, new_g = fast.descend(qs, qg, active, steps, best, since, patience, chunk, step, tol, max_move,
                                    guard, moves)
        for i in range(n):
            if len(new_s[i]):
                trace_s[i].append(new_s[i])
                trace_g[i].append(new_g[i])
        done += chunk
    converged = np.linalg.norm(qs - qg, axis=1) < tol  # stalled queries are inactive but not converged
    return trace_s, trace_g, converged, steps, stopped


def extract_paths(model: TimeField, starts: np.ndarray, goals: np.ndarray, step: float = 0.03,
                  tol: float | None = None, max_steps: int = 1500, max_move: float | None = None,
                  should_stop: Callable[[], bool] | None = None, patience: int = 300,
                  guard: ClearanceGuard | None = None, keep_traces: bool = False,
                  fallback: bool = False) -> DescentResult:
    """Bidirectional descent for queries ``starts, goals [n, d]`` (metres); returns paths of every query.

    ``step`` is gamma in metres at unit speed; ``tol`` (default ``2 step``) the meeting distance;
    ``max_move`` (default ``2 step``) caps one move where the field's gradient is nearly zero.
    Unconverged queries get their two traces joined by a straight segment (the validator judges them).
    A query whose two ends have not come ``step`` closer for ``patience`` steps is stopped as stalled
    (not converged); it would not have met within the budget either, and it costs less planning time.
    ``should_stop`` (e.g. an OMPL termination condition) is polled every :data:`CHUNK` steps and ends the
    descent. ``guard`` (optional) keeps moved points at least its margin clear of obstacles.
    ``fallback``: a query whose bidirectional descent stalls is descended again from its start towards
    the fixed goal, and if that stalls too, from the goal towards the fixed start (one-sided eq. 9; the
    learnt field's spurious minima differ between the three, so together they solve more queries).
    The steps run compiled (:class:`~fbnt_ompl.field.fast.FastField`); ``model`` may be either.
    """
    fast = model if isinstance(model, FastField) else FastField(model)  # compiled steps, same values
    qs = np.array(starts, float, ndmin=2)
    qg = np.array(goals, float, ndmin=2)
    n = len(qs)
    tol = 2 * step if tol is None else tol
    max_move = 2 * step if max_move is None else max_move
    trace_s, trace_g, converged, steps, stopped = _descent_pass(fast, qs, qg, 0, step, tol, max_steps, max_move,
                                                                should_stop, patience, guard)
    mode = np.zeros(n, np.int64)
    for m in ((1, 2) if fallback else ()):
        todo = np.nonzero(~converged)[0]
        if stopped or len(todo) == 0:
            break
        ts, tg, conv, st, stopped = _descent_pass(fast, qs[todo], qg[todo], m, step, tol, max_steps, max_move,
                                                  should_stop, patience, guard)
        steps[todo] += st
        for j, i in enumerate(todo):
            if conv[j]:
                trace_s[i], trace_g[i], converged[i], mode[i] = ts[j], tg[j], True, m
    traces = [(np.vstack(trace_s[i]), np.vstack(trace_g[i])) for i in range(n)] if keep_traces else None
    paths = []
    for i in range(n):
        p = np.vstack(trace_s[i] + [t[::-1] for t in trace_g[i][::-1]])
        keep = np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9]
        keep[-1] = True
        paths.append(p[keep])
    return DescentResult(paths, converged, steps, traces, mode)
