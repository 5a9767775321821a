"""Path extraction by bidirectional descent of the time field (paper eq. 9), many queries at once.

Start and goal move together: ``qs <- qs - gamma S^2(qs) grad_qs T(qs, qg)`` and the same for ``qg``,
with ``S = 1 / |grad T|``, so each end moves ``gamma S`` metres per step (slower near obstacles).
A query stops when its two ends are closer than ``tol``; its path is the start's trace followed by
the reversed goal's trace, ending exactly at the query's start and goal. Without the options below
nothing but the field moves the points; the only post-processing drops waypoints closer than
``1e-9`` m to the previous one.

Three switchable additions to eq. 9 (all on in :class:`~fbnt_ompl.ompl.planners.fbnt.FBNTPlanner`):

* :class:`ClearanceGuard`: each moved point is pushed back up the map's clearance gradient when its
  robot clearance falls below a small margin. The learnt field is smoother than the walls it models
  (its speed at contact is a few times the target), so unguarded descents clip corners; the guard
  removes the part of a step that enters the wall and keeps the part along it.
* ``fallback``: a query whose bidirectional descent stalls is descended again one-sided (only the
  start moves, then only the goal); the three descents get stuck in different spurious minima.
* ``follow`` (2D, with the guard): an end still stalled against an obstacle follows the obstacle's
  boundary, both ways round, until T falls below its value at the stall and the field points away from
  the obstacle (the leave rule of the Bug planners); then the bidirectional descent resumes. A few rounds.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable, TYPE_CHECKING

import numpy as np

from fbnt_ompl.core.sdf import clearance_batch, flat_grid
from fbnt_ompl.descent.options import DEFAULT_GUARD
from fbnt_ompl.field.kernels.fbnt import FastField
from fbnt_ompl.field.representation import compiled
from fbnt_ompl.core.world import GridWorld

if TYPE_CHECKING:  # the torch module; planning runs on its compiled twin without torch
    from fbnt_ompl.field.fbnt import TimeField


CHUNK = 64
"""Descent steps per compiled call; the stop condition is polled between calls."""

PATIENCE = 300
"""Steps without progress after which a descent counts as stalled (:func:`extract_paths`' default)."""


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
    stride: float = 1.0
    """Most times the eq. 9 move that a descent step may take where the clearance allows (at most half the robot
    clearance at the moving end: :func:`~fbnt_ompl.field.kernels.common.step_update`); 1 = eq. 9's moves."""

    @classmethod
    def from_world(cls, world: GridWorld, robot_radius: float, margin: float = DEFAULT_GUARD,
                   grid: GridWorld | None = None, stride: float = 1.0) -> "ClearanceGuard":
        """The guard of a robot of ``robot_radius`` metres in ``world`` (``grid``: its planning grid, if at hand)."""
        g = world.planning_grid(robot_radius) if grid is None else grid
        return cls(np.ascontiguousarray(g.signed_distance_grid - robot_radius, dtype=float),
                   np.asarray(g.origin, float), float(g.resolution), float(margin), float(stride))

    def clearance_and_normal(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clearance ``[n]`` (metres) and its unit gradient ``[n, d]`` (away from obstacles) at points ``x [n, d]``.

        The compiled guard's multilinear interpolation of the grid; the gradient is that of the
        interpolant, so a point moved along it gains clearance at once.
        """
        x = np.ascontiguousarray(np.atleast_2d(x), dtype=float)
        val, grad = clearance_batch(x, *self.compiled_args(x.shape[1])[1:])
        return val, grad / np.maximum(np.linalg.norm(grad, axis=1, keepdims=True), 1e-12)

    def compiled_args(self, dim: int) -> tuple:
        """Arguments of the compiled descent: margin, flat grid, shape, strides, origin, cell size."""
        if self.clearance.ndim != dim:
            raise ValueError(f"clearance grid is {self.clearance.ndim}D but the points are {dim}D")
        return self._compiled_args

    @cached_property
    def _compiled_args(self) -> tuple:
        """:meth:`compiled_args`, made once (every descent call passes them)."""
        return (float(self.margin), *flat_grid(self.clearance), np.asarray(self.origin, float), float(self.resolution))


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
    """``[n]`` int: the pass whose path is returned: 0 bidirectional, 1 start only, 2 goal only (see ``fallback``),
    3 bidirectional after boundary following (see ``follow``)."""
    refined: np.ndarray | None = None
    """``[n]`` bool: the path was replaced by a faster refinement
    (:func:`~fbnt_ompl.descent.subgoals.descend_or_chain` with a refiner)."""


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


WALL_CONTACT = 0.1
"""Robot clearance in metres below which a stalled end counts as pressed against an obstacle (wall following)."""


def follow_boundary(fast: FastField, guard: ClearanceGuard, p: np.ndarray, other: np.ndarray, step: float,
                    max_length: float, tol: float) -> tuple[np.ndarray, list, np.ndarray]:
    """Bug-style boundary following (2D) from stalled points ``p [m, 2]`` towards fixed ``other [m, 2]``.

    Each point walks along the level set of its robot clearance (never below the guard's margin) both
    ways round the obstacle it presses against, in steps of ``step`` metres, until ``T(., other)`` has
    dropped ``2 step`` below its value at ``p`` while ``-grad T`` points away from the obstacle (the
    descent can go on from there), or it comes within ``tol`` of ``other``, or ``max_length`` is walked.
    The side that leaves first wins. Returns the leave points ``[m, 2]`` (``p`` where neither side left),
    the walked traces (``[k_i, 2]`` each, empty where neither left) and which points left ``[m]``.
    """
    m = len(p)
    walk = np.concatenate([p, p]).astype(float)  # [2m, 2] two walkers per point
    goal = np.concatenate([other, other]).astype(float)
    side = np.r_[np.ones(m), -np.ones(m)]  # [2m] +1 anticlockwise round the obstacle, -1 clockwise
    level = np.maximum(guard.clearance_and_normal(walk)[0], guard.margin)  # [2m] clearance to keep
    t_hit = fast.both_grads(walk, goal)[0]  # [2m]
    done = np.zeros(2 * m, bool)
    steps_to_leave = np.full(2 * m, np.iinfo(np.int64).max)
    traces = [[] for _ in range(2 * m)]
    for k in range(int(np.ceil(max_length / step))):
        act = np.nonzero(~done)[0]
        if len(act) == 0:
            break
        _, nrm = guard.clearance_and_normal(walk[act])
        tangent = side[act, None] * np.stack([-nrm[:, 1], nrm[:, 0]], axis=1)
        q = walk[act] + step * tangent
        c, nrm = guard.clearance_and_normal(q)
        q = q + (level[act] - c)[:, None] * nrm  # back onto the clearance level
        walk[act] = q
        t, g, _ = fast.both_grads(q, goal[act])
        leave = ((t < t_hit[act] - 2 * step) & ((-g * nrm).sum(1) > 0)) | (np.linalg.norm(q - goal[act], axis=1) < tol)
        for j, i in enumerate(act):
            traces[i].append(q[j])
        done[act[leave]] = True
        steps_to_leave[act[leave]] = k
    first = np.where(steps_to_leave[:m] <= steps_to_leave[m:], np.arange(m), np.arange(m) + m)  # [m] winning walker
    left = done[first]
    out = np.where(left[:, None], walk[first], p)
    return out, [np.array(traces[w]) if ok else np.empty((0, p.shape[1])) for w, ok in zip(first, left)], left


def extract_paths(model: TimeField, starts: np.ndarray, goals: np.ndarray, step: float = 0.03,
                  tol: float | None = None, max_steps: int = 1500, max_move: float | None = None,
                  should_stop: Callable[[], bool] | None = None, patience: int = PATIENCE,
                  guard: ClearanceGuard | None = None, keep_traces: bool = False,
                  fallback: bool = False, follow: int = 0, follow_length: float = 20.0) -> DescentResult:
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
    ``follow`` (2D, needs ``guard``): up to that many rounds, for queries still stalled, each end pressed
    against an obstacle follows its boundary (:func:`follow_boundary`, at most ``follow_length`` metres)
    until the field descends again, and the bidirectional descent resumes from there.
    The steps run compiled (:class:`~fbnt_ompl.field.kernels.fbnt.FastField`); ``model`` may be either.
    """
    fast = compiled(model)  # the inference twin, same values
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
    for _ in range(follow if guard is not None and qs.shape[1] == 2 else 0):
        todo = np.nonzero(~converged)[0]
        if stopped or len(todo) == 0:
            break
        ends = [np.array([trace_s[i][-1][-1] for i in todo]), np.array([trace_g[i][-1][-1] for i in todo])]
        moved = np.zeros(len(todo), bool)
        for e, traces_e in ((0, trace_s), (1, trace_g)):
            press = np.nonzero(guard.clearance_and_normal(ends[e])[0] < WALL_CONTACT)[0]
            if len(press) == 0:
                continue
            new, walked, left = follow_boundary(fast, guard, ends[e][press], ends[1 - e][press], max(step, 0.05),
                                                follow_length, tol)
            for j in np.nonzero(left)[0]:
                traces_e[todo[press[j]]].append(walked[j])
            ends[e][press] = new
            moved[press] |= left
        go = todo[moved]
        if len(go) == 0:
            break
        ts, tg, conv, st, stopped = _descent_pass(fast, ends[0][moved], ends[1][moved], 0, step, tol, max_steps,
                                                  max_move, should_stop, patience, guard)
        steps[go] += st
        for j, i in enumerate(go):
            trace_s[i].extend(ts[j][1:])
            trace_g[i].extend(tg[j][1:])
            if conv[j]:
                converged[i], mode[i] = True, 3
    traces = [(np.vstack(trace_s[i]), np.vstack(trace_g[i])) for i in range(n)] if keep_traces else None
    paths = []
    for i in range(n):
        p = np.vstack(trace_s[i] + [t[::-1] for t in trace_g[i][::-1]])
        keep = np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9]
        keep[-1] = True
        paths.append(p[keep])
    return DescentResult(paths, converged, steps, traces, mode)
