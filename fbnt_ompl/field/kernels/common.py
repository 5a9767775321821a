"""Compiled (numba) parts of the descent that every field representation shares: the eq. 9 step with its clearance
guard, and the driver that calls a representation's descent kernel and splits its traces."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fbnt_ompl.core.sdf import _clearance, _clearance_2d


@njit(cache=True)
def _guard(x, guard, grid, shape, gstrides, origin, res, grad):
    """Push ``x [d]`` in place up the clearance gradient until its clearance is at least ``guard`` (3 tries)."""
    two = x.shape[0] == 2
    for _ in range(3):
        c = _clearance_2d(x, grid, shape, gstrides, origin, res, grad) if two else \
            _clearance(x, grid, shape, gstrides, origin, res, grad)
        if c >= guard:
            return
        gn = 0.0
        for a in range(x.shape[0]):
            gn += grad[a] * grad[a]
        gn = math.sqrt(gn)
        if gn < 1e-9:
            return
        for a in range(x.shape[0]):
            x[a] += (guard - c) * grad[a] / gn


@njit(cache=True)
def step_update(qs, qg, idx, gs, gg, active, moves, steps, best, since, patience, step, tol, max_move, trace_s,
                trace_g, rec, guard, cgrid, cshape, cstrides, corigin, cres, stride):
    """One step of eq. 9 for the queries ``idx`` whose gradients are ``gs, gg [len(idx), d]``, in place.

    ``moves [n]``: 0 moves both ends (bidirectional), 1 only the start, 2 only the goal.
    Each end moves ``step * grad T / |grad T|^2`` (``gamma S^2 grad T``, i.e. ``step * S`` metres),
    capped at ``max_move``, then (when ``guard`` is finite) pushed up the clearance grid ``cgrid`` until its
    clearance is at least ``guard`` metres; a query stops when its ends are closer than ``tol``, or (stalled) when
    their distance has not dropped below ``best`` by ``step`` for ``patience`` steps (``since`` counts
    them; both carry over between calls). The new points go to ``trace_* [n, m, d]`` at ``rec [n]`` (advanced).

    ``stride`` > 1 (with the guard): where the robot clearance ``c`` at an end allows, its move is lengthened up to
    ``stride`` times, but to at most ``c / 2`` (the robot stays in the free disc of radius ``c`` around the end along
    the whole move) and at most a third of the distance between the two ends (they do not pass each other); a move
    is never shortened below eq. 9's.
    """
    d = qs.shape[1]
    cg = np.empty(d)
    use_guard = guard > -math.inf
    adapt = use_guard and stride > 1.0
    for j in range(len(idx)):
        i = idx[j]
        gap = 0.0  # distance between the two ends before this step
        if adapt:
            for a in range(d):
                gap += (qs[i, a] - qg[i, a]) ** 2
            gap = math.sqrt(gap)
        for end in range(2):
            if moves[i] == 2 - end:  # 1: only the start moves, 2: only the goal
                continue
            g = gs[j] if end == 0 else gg[j]
            g2 = 1e-12
            for a in range(d):
                g2 += g[a] * g[a]
            ln = step * math.sqrt(g2 - 1e-12) / g2  # |move| = step |g| / |g|^2
            cap = min(1.0, max_move / max(ln, 1e-12))
            if adapt:  # a longer move where the clearance allows (see the docstring)
                base = ln * cap
                x = qs[i] if end == 0 else qg[i]
                c = _clearance_2d(x, cgrid, cshape, cstrides, corigin, cres, cg) if d == 2 else \
                    _clearance(x, cgrid, cshape, cstrides, corigin, cres, cg)
                longer = min(stride * base, 0.5 * c, gap / 3.0)
                if longer > base:
                    cap *= longer / base
            for a in range(d):
                mv = step * g[a] / g2 * cap
                if end == 0:
                    qs[i, a] -= mv
                else:
                    qg[i, a] -= mv
            if use_guard:
                _guard(qs[i] if end == 0 else qg[i], guard, cgrid, cshape, cstrides, corigin, cres, cg)
        for a in range(d):
            trace_s[i, rec[i], a] = qs[i, a]
            trace_g[i, rec[i], a] = qg[i, a]
        rec[i] += 1
        steps[i] += 1
        dist2 = 0.0
        for a in range(d):
            dist2 += (qs[i, a] - qg[i, a]) ** 2
        dist = math.sqrt(dist2)
        if dist < tol:
            active[i] = False
        elif dist < best[i] - step:
            best[i] = dist
            since[i] = 0
        else:
            since[i] += 1
            if since[i] > patience:
                active[i] = False


def _NO_GUARD(d: int) -> tuple:  # noqa: N802 - arguments of _descend that switch the guard off (and strides)
    return (-math.inf, np.zeros(1), np.ones(d, np.int64), np.ones(d, np.int64), np.zeros(d), 1.0, 1.0)


def run_descent(kernel, field_args: tuple, qs: np.ndarray, qg: np.ndarray, active: np.ndarray, steps: np.ndarray,
                best: np.ndarray, since: np.ndarray, patience: int, n_steps: int, step: float, tol: float,
                max_move: float, guard=None, moves: np.ndarray | None = None) -> tuple[list, list]:
    """Call a compiled descent ``kernel`` (a field's ``_descend``, whose last arguments are ``field_args``) and
    split its traces per query: the body of every twin's ``descend`` (see :meth:`FastField.descend`)."""
    n, d = qs.shape
    ts = np.empty((n, n_steps, d))
    tg = np.empty((n, n_steps, d))
    g = (*guard.compiled_args(d), float(guard.stride)) if guard is not None else _NO_GUARD(d)
    moves = np.zeros(n, np.int64) if moves is None else np.asarray(moves, np.int64)
    rec = kernel(qs, qg, active, moves, steps, best, since, int(patience), int(n_steps), float(step), float(tol),
                 float(max_move), ts, tg, *g, *field_args)
    return [ts[i, : rec[i]] for i in range(n)], [tg[i, : rec[i]] for i in range(n)]
