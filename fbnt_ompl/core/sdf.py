"""Compiled (numba) interpolation of a signed-distance grid and the travel time under the TSDF speed along motions.

One multilinear interpolation (cell centres) serves the clearance guard of the descent, the objectives' motion
costs and the planners; its numpy twin is :meth:`fbnt_ompl.core.world.GridWorld.distance`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def flat_grid(grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A grid as the compiled interpolation takes it: flat values, shape and row-major strides (``int64``)."""
    grid = np.ascontiguousarray(grid, dtype=float)
    shape = np.asarray(grid.shape, np.int64)
    strides = np.asarray([int(np.prod(shape[a + 1:])) for a in range(grid.ndim)], np.int64)
    return grid.reshape(-1), shape, strides


def world_grid(world) -> tuple:
    """A world's signed-distance grid as the compiled kernels take it: ``(*flat_grid(...), origin, resolution)``
    (made once per world: its distance grid does not change)."""
    args = world.__dict__.get("_compiled_grid")
    if args is None:
        args = (*flat_grid(world.signed_distance_grid), np.asarray(world.origin, float), float(world.resolution))
        world.__dict__["_compiled_grid"] = args
    return args


@njit(cache=True)
def _clearance(x, grid, shape, gstrides, origin, res, grad):
    """Multilinear interpolation of the clearance ``grid`` (flat, cell centres) at ``x [d]``; gradient into ``grad``."""
    d = x.shape[0]
    i0 = np.empty(d, np.int64)
    t = np.empty(d)
    for a in range(d):
        u = (x[a] - origin[a]) / res - 0.5
        i = min(max(math.floor(u), 0.0), max(shape[a] - 2.0, 0.0))
        i0[a] = int(i)
        t[a] = min(max(u - i, 0.0), 1.0)
        grad[a] = 0.0
    val = 0.0
    for c in range(1 << d):
        flat = 0
        w = 1.0
        for a in range(d):
            b = (c >> a) & 1
            flat += min(i0[a] + b, shape[a] - 1) * gstrides[a]
            w *= t[a] if b else 1.0 - t[a]
        v = grid[flat]
        val += w * v
        for a in range(d):
            g = v / res if (c >> a) & 1 else -v / res
            for e in range(d):
                if e != a:
                    g *= t[e] if (c >> e) & 1 else 1.0 - t[e]
            grad[a] += g
    return val


@njit(cache=True)
def _clearance_2d(x, grid, shape, gstrides, origin, res, grad):
    """:func:`_clearance` for ``d = 2`` without temporary arrays (the same operations in the same order)."""
    u0 = (x[0] - origin[0]) / res - 0.5
    u1 = (x[1] - origin[1]) / res - 0.5
    f0 = min(max(math.floor(u0), 0.0), max(shape[0] - 2.0, 0.0))
    f1 = min(max(math.floor(u1), 0.0), max(shape[1] - 2.0, 0.0))
    i0, i1 = int(f0), int(f1)
    t0 = min(max(u0 - f0, 0.0), 1.0)
    t1 = min(max(u1 - f1, 0.0), 1.0)
    a0, a1 = i0 * gstrides[0], min(i0 + 1, shape[0] - 1) * gstrides[0]
    b0, b1 = i1 * gstrides[1], min(i1 + 1, shape[1] - 1) * gstrides[1]
    v00, v10, v01, v11 = grid[a0 + b0], grid[a1 + b0], grid[a0 + b1], grid[a1 + b1]
    val = (1.0 - t0) * (1.0 - t1) * v00
    val += t0 * (1.0 - t1) * v10
    val += (1.0 - t0) * t1 * v01
    val += t0 * t1 * v11
    g0 = -v00 / res * (1.0 - t1)
    g0 += v10 / res * (1.0 - t1)
    g0 += -v01 / res * t1
    g0 += v11 / res * t1
    g1 = -v00 / res * (1.0 - t0)
    g1 += -v10 / res * t0
    g1 += v01 / res * (1.0 - t0)
    g1 += v11 / res * t0
    grad[0] = g0
    grad[1] = g1
    return val


@njit(cache=True)
def clearance_batch(X, grid, shape, gstrides, origin, res):
    """:func:`_clearance` at every row of ``X [n, d]``: values ``[n]`` and gradients ``[n, d]``."""
    n, d = X.shape
    vals = np.empty(n)
    grads = np.empty((n, d))
    g = np.empty(d)
    two = d == 2
    for i in range(n):
        vals[i] = _clearance_2d(X[i], grid, shape, gstrides, origin, res, g) if two else \
            _clearance(X[i], grid, shape, gstrides, origin, res, g)
        grads[i] = g
    return vals, grads


@njit(cache=True)
def inverse_speed(c, d_min, d_max, s_const):
    """``1 / S*`` at robot clearance ``c`` (metres): the TSDF speed of :func:`fbnt_ompl.field.speed.target_speed`."""
    t = s_const / d_max * min(max(c, d_min), d_max)
    return 1.0 / (t * t * (2.0 - t) * (2.0 - t))


@njit(cache=True)
def inverse_speed_grad(c, d_min, d_max, s_const):
    """:func:`inverse_speed` at ``c`` and its derivative ``d(1/S*)/dc`` (0 where the clearance is clipped)."""
    w = inverse_speed(c, d_min, d_max, s_const)
    if c <= d_min or c >= d_max:
        return w, 0.0
    t = s_const / d_max * c
    s = t * t * (2.0 - t) * (2.0 - t)
    return w, -(4.0 * t * (2.0 - t) * (1.0 - t)) / (s * s) * s_const / d_max


@njit(cache=True)
def motion_time(a, b, cap, step, limit, grid, shape, gstrides, origin, res, radius, d_min, d_max, s_const, g, p):
    """Seconds of the straight motion ``a -> b`` (``[d]``): trapezoid rule of :func:`inverse_speed` at pieces of at
    most ``step`` metres, the clearance interpolated from the signed distance ``grid`` (as :func:`_clearance`);
    ``cap`` as soon as the integral reaches it, ``inf`` at the first point whose signed distance is below ``limit``
    (``-inf``: no limit). ``g`` and ``p`` are scratch arrays ``[d]``."""
    d = a.shape[0]
    two = d == 2
    length = 0.0
    for k in range(d):
        length += (b[k] - a[k]) ** 2
    length = math.sqrt(length)
    m = max(1, int(math.ceil(length / step)))
    piece = length / m
    total = 0.0
    for j in range(m + 1):
        f = j / m
        for k in range(d):
            p[k] = a[k] + f * (b[k] - a[k])
        sd = _clearance_2d(p, grid, shape, gstrides, origin, res, g) if two else \
            _clearance(p, grid, shape, gstrides, origin, res, g)
        if sd < limit:
            return math.inf
        inv = inverse_speed(sd - radius, d_min, d_max, s_const)
        total += 0.5 * inv if j == 0 or j == m else inv
        if piece * total >= cap:
            return cap
    return piece * total


@njit(cache=True)
def motion_time_batch(A, B, cap, step, grid, shape, gstrides, origin, res, radius, d_min, d_max, s_const):
    """Compiled twin of :func:`fbnt_ompl.field.speed.motion_time` for the motions ``A[i] -> B[i]`` (``[n, d]``):
    :func:`motion_time` of each, no clearance limit; returns seconds ``[n]``, or ``cap[i]`` as soon as the integral
    reaches it (``min(time, cap)``: a motion through a wall stops early)."""
    n, d = A.shape
    out = np.empty(n)
    g = np.empty(d)
    p = np.empty(d)
    for i in range(n):
        out[i] = motion_time(A[i], B[i], cap[i], step, -math.inf, grid, shape, gstrides, origin, res, radius, d_min,
                             d_max, s_const, g, p)
    return out


@njit(cache=True)
def segment_clear_batch(A, B, step, limit, grid, shape, gstrides, origin, res):
    """Whether the straight motions ``A[i] -> B[i]`` (``[n, d]``) keep the interpolated signed distance ``grid``
    (flat, cell centres, as :func:`_clearance`) at or above ``limit`` metres at every point ``step`` metres apart,
    both ends included -> ``[n]`` bool; each motion stops at its first point below."""
    n, d = A.shape
    out = np.ones(n, np.bool_)
    g = np.empty(d)
    p = np.empty(d)
    two = d == 2
    for i in range(n):
        length = 0.0
        for a in range(d):
            length += (B[i, a] - A[i, a]) ** 2
        m = max(1, int(math.ceil(math.sqrt(length) / step)))
        for j in range(m + 1):
            f = j / m
            for a in range(d):
                p[a] = A[i, a] + f * (B[i, a] - A[i, a])
            sd = _clearance_2d(p, grid, shape, gstrides, origin, res, g) if two else \
                _clearance(p, grid, shape, gstrides, origin, res, g)
            if sd < limit:
                out[i] = False
                break
    return out
