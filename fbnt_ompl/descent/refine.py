"""Refinement of a found path under the travel-time objective: shortcuts and an elastic band, no solver.

The descent's aids (guard, boundary following, subgoal chains) hand back valid paths that can slide along
walls and take detours. This module lowers a path's travel time ``J = integral ds / S*(q)`` (the cost T
estimates, :func:`fbnt_ompl.field.speed.motion_time`) in two compiled passes, using only the map's signed
distance and the TSDF speed:

1. *Shortcuts.* From each kept vertex, the farthest later vertex of the path's Ramer-Douglas-Peucker
   simplification is joined straight where that segment keeps the clearance margin and takes less time than
   the stretch of path it replaces.
2. *Elastic band.* The shortcut path, resampled every ``spacing`` metres, descends the discrete travel time
   ``J = sum_k l_k (w_k + w_k+1) / 2`` with ``w = 1 / S*``: each interior point moves against the part of
   ``dJ/dx_k`` normal to the path, scaled by the inverse of the tension's stiffness ``w_k (1/l_k-1 + 1/l_k)``,
   never more than a quarter of a spacing per iteration and never below the clearance margin. Tension
   straightens the path; the gradient of ``w`` pushes it out of the slow band along walls. The band runs in
   stages from coarse to fine (:attr:`PathRefiner.stages`): a coarse band has fewer points and moves farther per
   iteration, so a few cheap iterations do what many fine ones would; the last stage is at ``spacing``.

:meth:`PathRefiner.refine` returns the best of the three (descent path, shortcut path, relaxed path) that the
caller's collision check accepts and that takes the least time; a path is never made slower. A staged band whose
path fails the check, leaves a point below the clearance limit or is no faster than the shortcut (a coarse band's
segments can cut a corner that its points do not see) is replaced by the one-stage band at ``spacing`` before the
choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from numba import njit

from fbnt_ompl.core.paths import rdp, rdp_mask
from fbnt_ompl.core.sdf import _clearance, _clearance_2d, inverse_speed_grad, motion_time
from fbnt_ompl.descent.options import DEFAULT_GUARD
from fbnt_ompl.field.config import SpeedConfig
from fbnt_ompl.field.speed import TravelTime, max_speed


@njit(cache=True)
def _shortcut(P, cand, step, limit, grid, shape, gstrides, origin, res, radius, d_min, d_max, s_const):
    """Greedy shortcuts of the path ``P [n, d]`` between its vertices ``cand [m]`` (increasing, first and last
    included): from each kept vertex, the farthest candidate joined by a faster free segment. Returns the kept
    indices into ``P``."""
    n, d = P.shape
    g, p = np.empty(d), np.empty(d)
    cum = np.zeros(n)  # [n] travel time along P up to each point
    for i in range(n - 1):
        cum[i + 1] = cum[i] + motion_time(P[i], P[i + 1], math.inf, step, -math.inf, grid, shape, gstrides, origin,
                                          res, radius, d_min, d_max, s_const, g, p)
    m = cand.shape[0]
    keep = [cand[0]]
    a = 0
    while a < m - 1:
        nxt = a + 1
        for b in range(m - 1, a + 1, -1):
            i, j = cand[a], cand[b]
            cap = cum[j] - cum[i]  # a shortcut must be faster than the stretch it replaces, and keep the limit
            if motion_time(P[i], P[j], cap, step, limit, grid, shape, gstrides, origin, res, radius, d_min, d_max,
                           s_const, g, p) < cap:
                nxt = b
                break
        if nxt == a + 1:
            # no shortcut from here: keep the original points up to the next candidate
            for k in range(cand[a] + 1, cand[a + 1]):
                keep.append(k)
        keep.append(cand[nxt])
        a = nxt
    return np.array(keep)


@njit(cache=True)
def _path_time(P, step, grid, shape, gstrides, origin, res, radius, d_min, d_max, s_const):
    """Travel time of the polyline ``P [n, d]`` (:func:`~fbnt_ompl.core.sdf.motion_time` per segment, summed in
    order)."""
    d = P.shape[1]
    g, p = np.empty(d), np.empty(d)
    total = 0.0
    for i in range(P.shape[0] - 1):
        total += motion_time(P[i], P[i + 1], math.inf, step, -math.inf, grid, shape, gstrides, origin, res, radius,
                             d_min, d_max, s_const, g, p)
    return total


@njit(cache=True)
def _keeps_limit(X, limit, grid, shape, gstrides, origin, res):
    """Whether every point of ``X [n, d]`` has a signed distance of at least ``limit`` metres."""
    g = np.empty(X.shape[1])
    for k in range(X.shape[0]):
        if _clearance(X[k], grid, shape, gstrides, origin, res, g) < limit:
            return False
    return True


@njit(cache=True)
def _resample(X, spacing):
    """Points every ``spacing`` metres or less along the polyline ``X [n, d]`` by arc length, ends included."""
    n, d = X.shape
    cum = np.zeros(n)
    for i in range(n - 1):
        s = 0.0
        for a in range(d):
            s += (X[i + 1, a] - X[i, a]) ** 2
        cum[i + 1] = cum[i] + math.sqrt(s)
    m = max(1, int(math.ceil(cum[n - 1] / spacing)))
    out = np.empty((m + 1, d))
    j = 0
    for k in range(m + 1):
        s = cum[n - 1] * k / m
        while j < n - 2 and cum[j + 1] < s:
            j += 1
        seg = cum[j + 1] - cum[j]
        f = 0.0 if seg <= 0.0 else min(max((s - cum[j]) / seg, 0.0), 1.0)
        for a in range(d):
            out[k, a] = X[j, a] + f * (X[j + 1, a] - X[j, a])
    out[0] = X[0]
    out[m] = X[n - 1]
    return out


@njit(cache=True)
def _band(P, spacing, iters, every, rate, limit, grid, shape, gstrides, origin, res, radius, d_min, d_max, s_const):
    """The elastic band of ``P``: resampled at ``spacing``, ``iters`` iterations of :func:`_relax`, resampled every
    ``every`` of them."""
    X = _resample(P, spacing)
    done = 0
    while done < iters and X.shape[0] >= 3:
        k = min(every, iters - done)
        _relax(X, k, rate, limit, grid, shape, gstrides, origin, res, radius, d_min, d_max, s_const)
        done += k
        if done < iters:
            X = _resample(X, spacing)
    return X


@njit(cache=True)
def _relax(X, iters, rate, limit, grid, shape, gstrides, origin, res, radius, d_min, d_max, s_const):
    """``iters`` elastic-band iterations on ``X [n, d]`` (in place; the ends stay fixed), see the module text."""
    n, d = X.shape
    w = np.empty(n)
    gw = np.empty((n, d))
    g = np.empty(d)
    q = np.empty(d)
    sd = np.empty(n)
    two = d == 2
    for _ in range(iters):
        for k in range(n):
            sd[k] = _clearance_2d(X[k], grid, shape, gstrides, origin, res, g) if two else \
                _clearance(X[k], grid, shape, gstrides, origin, res, g)
            wk, dw = inverse_speed_grad(sd[k] - radius, d_min, d_max, s_const)
            w[k] = wk
            for a in range(d):
                gw[k, a] = dw * g[a]
        for k in range(1, n - 1):
            l0 = 0.0
            l1 = 0.0
            tn = 0.0
            for a in range(d):
                l0 += (X[k, a] - X[k - 1, a]) ** 2
                l1 += (X[k + 1, a] - X[k, a]) ** 2
                tn += (X[k + 1, a] - X[k - 1, a]) ** 2
            l0, l1, tn = math.sqrt(l0), math.sqrt(l1), math.sqrt(tn)
            if l0 < 1e-9 or l1 < 1e-9 or tn < 1e-9:
                continue
            dot = 0.0
            for a in range(d):
                g[a] = (0.5 * (w[k - 1] + w[k]) * (X[k, a] - X[k - 1, a]) / l0
                        - 0.5 * (w[k] + w[k + 1]) * (X[k + 1, a] - X[k, a]) / l1
                        + 0.5 * (l0 + l1) * gw[k, a])  # dJ/dx_k
                dot += g[a] * (X[k + 1, a] - X[k - 1, a]) / tn
            stiff = w[k] * (1.0 / l0 + 1.0 / l1)
            move = 0.0
            for a in range(d):
                q[a] = -rate * (g[a] - dot * (X[k + 1, a] - X[k - 1, a]) / tn) / stiff  # normal part only
                move += q[a] ** 2
            move = math.sqrt(move)
            cap = 0.25 * min(l0, l1)
            if move > cap:
                for a in range(d):
                    q[a] *= cap / move
            for a in range(d):
                q[a] += X[k, a]
            # the interpolated distance changes by at most sqrt(d) <= 2 times the move (d <= 3): check only near the limit
            if sd[k] - limit > 2.0 * min(move, cap) or (_clearance_2d(q, grid, shape, gstrides, origin, res, g)
                                                        if two else _clearance(q, grid, shape, gstrides, origin,
                                                                               res, g)) >= limit:
                for a in range(d):
                    X[k, a] = q[a]
    return X


@dataclass(frozen=True)
class PathRefiner:
    """Refines paths on one map for one robot and speed model (build with :meth:`from_world`)."""

    args: tuple
    """The compiled kernels' grid and TSDF arguments (those of :class:`~fbnt_ompl.field.speed.TravelTime` on the
    planning grid)."""
    step: float
    """Travel-time and clearance sampling step along a segment (metres; the validator's resolution)."""
    limit: float
    """Smallest signed distance a refined point or shortcut may have: robot radius plus the margin (metres)."""
    spacing: float = 0.1
    """Point spacing of the elastic band (metres)."""
    iterations: int = 60
    """Iterations of the one-stage elastic band (resampled to :attr:`spacing` every :data:`RESAMPLE` of them):
    the band when :attr:`stages` is empty, and the fallback of a staged band."""
    stages: tuple = ((4.0, 10), (2.0, 10), (1.0, 20))
    """The staged band, coarse to fine: (spacing as a multiple of :attr:`spacing`, iterations) per stage, each from
    the last one's result; () = the one-stage band alone. Measured against the one-stage band in
    benchmarks/README.md (query speed)."""
    rate: float = 0.5
    """Step of an elastic-band iteration, as a fraction of the Newton step of the tension term."""
    simplify: float = 0.01
    """Ramer-Douglas-Peucker tolerance of the returned path (metres)."""
    top_speed: float = 1.0
    """The largest speed of the speed model (m/s): no path between two points is faster than their straight line at
    it."""
    bound_slack: float = 0.001
    """The elastic band is skipped where the shortcut's travel time is within this fraction of that lower bound
    (the band could gain at most as much); 0 = never skip. Measured in benchmarks/README.md (query speed)."""

    @classmethod
    def from_world(cls, world, robot_radius: float, speed: SpeedConfig, margin: Optional[float] = DEFAULT_GUARD,
                   **kw) -> "PathRefiner":
        """The refiner of a robot of ``robot_radius`` metres in ``world`` under ``speed``; refined paths keep
        ``margin`` metres of robot clearance (the descent guard's; None: 0). Clearance and speed come from the
        world's planning grid (cells at most r/2, as the guard's), which follows the walls the validator checks
        more closely than a coarse map grid."""
        travel = TravelTime.of(world, robot_radius, speed, grid=world.planning_grid(robot_radius))
        kw.setdefault("top_speed", max_speed(speed))
        return cls(travel.args, travel.step, float(robot_radius) + float(margin or 0.0), **kw)

    def time(self, path: np.ndarray) -> float:
        """Travel time in seconds of the polyline ``path [n, d]`` under S* (no clearance limit)."""
        return float(_path_time(np.ascontiguousarray(path, dtype=float), self.step, *self.args))

    def shortcut(self, path: np.ndarray) -> np.ndarray:
        """Pass 1: the path with faster free straight segments between its simplification's vertices."""
        p = np.ascontiguousarray(path, dtype=float)
        if len(p) < 3:
            return p
        cand = np.flatnonzero(rdp_mask(p, 0.5 * self.spacing)).astype(np.int64)  # [m] vertex indices
        return p[_shortcut(p, cand, self.step, self.limit, *self.args)]

    def relax(self, path: np.ndarray, stages: Optional[tuple] = None) -> np.ndarray:
        """Pass 2: the elastic band on ``path`` in ``stages`` ((spacing multiple, iterations) pairs, coarse to fine;
        default :attr:`stages`, or the one-stage band of :attr:`iterations` when that is empty), then simplified."""
        stages = self.stages if stages is None else stages
        x = np.ascontiguousarray(path, dtype=float)
        for mult, iters in stages or ((1.0, self.iterations),):
            x = _band(x, mult * self.spacing, int(iters), RESAMPLE, self.rate, self.limit, *self.args)
        return rdp(x, self.simplify)

    def warm_up(self, a: np.ndarray, b: np.ndarray) -> None:
        """Refine a three-point path from ``a [d]`` to ``b [d]`` (metres; accepting nothing), so that the compiled
        kernels are loaded (on a fresh install: compiled, seconds) before a timed solve needs them."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        self.refine(np.array([a, 0.5 * (a + b), b]), lambda p: False)

    def refine(self, path: np.ndarray, is_valid: Callable[[np.ndarray], bool]) -> np.ndarray:
        """The fastest of ``path``, its shortcut and its relaxed shortcut that ``is_valid`` accepts (``path`` itself
        is not checked again: the caller found it valid); without the relaxed one where the faster of the other two is
        within :attr:`bound_slack` of the straight line at :attr:`top_speed`."""
        path = np.asarray(path, float)
        short = self.shortcut(path)
        t_path, t_short = self.time(path), self.time(short)
        bound = float(np.linalg.norm(path[-1] - path[0])) / self.top_speed  # no path is faster
        if self.bound_slack > 0 and min(t_path, t_short) <= (1.0 + self.bound_slack) * bound:
            if t_short >= t_path:
                return path
            if is_valid(short):
                return short
        relaxed = self.relax(short)
        t_relaxed = self.time(relaxed)
        if self.stages:
            if t_relaxed < min(t_path, t_short) and _keeps_limit(relaxed, self.limit, *self.args[:5]) \
                    and is_valid(relaxed):
                return relaxed
            relaxed = self.relax(short, ())  # the fallback: the one-stage band
            t_relaxed = self.time(relaxed)
        for t, _, cand in sorted(((t_relaxed, 0, relaxed), (t_short, 1, short))):
            if t < t_path and is_valid(cand):
                return cand
        return path


RESAMPLE = 10
"""Elastic-band iterations between two resamplings of the band to its spacing."""
