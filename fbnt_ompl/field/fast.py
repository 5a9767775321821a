"""Compiled inference of a trained field for the planner's hot loop (numba, no autograd, float64).

:class:`FastField` evaluates exactly what :meth:`TimeField.embed_np` / :meth:`TimeField.both_grads`
evaluate - separable windows over the candidate boxes (at most 2^d per point), Fourier features,
sine layers with forward-mode tangents, window-weighted average (paper Sec. III-B/C), eq. 6 - in one
compiled loop, so a descent step for two points costs microseconds instead of ~60 numpy calls.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.typed import List

from fbnt_ompl.field.model import TimeField

_KINDS = {"gaussian": 0, "cosine": 1}


@njit(cache=True)
def _profile(u, kind, sigma, power):
    """1D window profile and its derivative d/du at ``u`` (half-widths); zero outside ``|u| < 1``."""
    if abs(u) >= 1.0:
        return 0.0, 0.0
    if kind == 0:
        g1 = math.exp(-0.5 / sigma**2)
        g = math.exp(-0.5 * u * u / sigma**2)
        base = (g - g1) / (1.0 - g1)
        dbase = -u / sigma**2 * g / (1.0 - g1)
    else:
        base = math.cos(0.5 * math.pi * u)
        dbase = -0.5 * math.pi * math.sin(0.5 * math.pi * u)
    if base <= 0.0:
        return 0.0, 0.0 if power != 1.0 else dbase
    if power == 1.0:
        return base, dbase
    return base**power, power * base ** (power - 1.0) * dbase


@njit(cache=True)
def _encode(x, s, box_lo, box_hi, freqs, Ws, bs, omega, phi, dphi):
    """SIREN of subdomain ``s`` at point ``x [d]``: value into ``phi [k]``, Jacobian into ``dphi [d, k]`` (per metre)."""
    d = x.shape[0]
    p = freqs.shape[2]
    h = np.empty((1 + d, 2 * p))
    for j in range(p):
        z = 0.0
        for a in range(d):
            width = box_hi[s, a] - box_lo[s, a]
            z += ((x[a] - box_lo[s, a]) / width - 0.5) * freqs[s, a, j]
        z *= 2.0 * math.pi
        cz, sz = math.cos(z), math.sin(z)
        h[0, j] = cz
        h[0, p + j] = sz
        for a in range(d):
            dz = 2.0 * math.pi * freqs[s, a, j] / (box_hi[s, a] - box_lo[s, a])
            h[1 + a, j] = -sz * dz
            h[1 + a, p + j] = cz * dz
    n = len(Ws)
    for li in range(n):
        W = Ws[li][s]  # [in, out]
        out = W.shape[1]
        a_ = h @ W  # [1 + d, out]
        b = bs[li][s]
        for o in range(out):
            a_[0, o] += b[o]
        if li < n - 1:
            for o in range(out):
                v = omega * a_[0, o]
                c = omega * math.cos(v)
                for r in range(1, 1 + d):
                    a_[r, o] *= c
                a_[0, o] = math.sin(v)
        h = a_
    k = h.shape[1]
    for o in range(k):
        phi[o] = h[0, o]
        for a in range(d):
            dphi[a, o] = h[1 + a, o]


@njit(cache=True)
def _embed(X, lo, cell, counts, half, kind, sigma, power, grid_to_kept, strides, centres, box_lo, box_hi,
           freqs, Ws, bs, omega, k):
    """Embeddings ``[N, k]`` and Jacobians ``[N, d, k]`` of points ``X [N, d]``."""
    n, d = X.shape
    emb = np.zeros((n, k))
    demb = np.zeros((n, d, k))
    phi = np.empty(k)
    dphi = np.empty((d, k))
    cells = np.empty((d, 2), np.int64)
    pv = np.empty((d, 2))
    dv = np.empty((d, 2))
    dw = np.empty(d)
    dwsum = np.empty(d)
    for i in range(n):
        x = X[i]
        for a in range(d):
            u = (x[a] - lo[a]) / cell[a]
            i0 = min(max(math.floor(u), 0.0), counts[a] - 1.0)
            nb = i0 + 1.0 if u - i0 >= 0.5 else i0 - 1.0
            cells[a, 0] = int(i0)
            cells[a, 1] = int(nb)
            for b in range(2):
                pv[a, b], dv[a, b] = _profile((u - cells[a, b] - 0.5) / half, kind, sigma, power)
                dv[a, b] /= half * cell[a]
        wsum = 0.0
        for a in range(d):
            dwsum[a] = 0.0
        for c in range(1 << d):
            flat = 0
            ok = True
            w = 1.0
            for a in range(d):
                b = (c >> a) & 1
                ci = cells[a, b]
                if ci < 0 or ci >= counts[a]:
                    ok = False
                    break
                flat += ci * strides[a]
                w *= pv[a, b]
            if not ok or w <= 0.0:
                continue
            s = grid_to_kept[flat]
            if s < 0:
                continue
            for j in range(d):
                g = dv[j, (c >> j) & 1]
                for a in range(d):
                    if a != j:
                        g *= pv[a, (c >> a) & 1]
                dw[j] = g
            _encode(x, s, box_lo, box_hi, freqs, Ws, bs, omega, phi, dphi)
            wsum += w
            for a in range(d):
                dwsum[a] += dw[a]
            for o in range(k):
                emb[i, o] += w * phi[o]
                for a in range(d):
                    demb[i, a, o] += dw[a] * phi[o] + w * dphi[a, o]
        if wsum > 0.0:
            for o in range(k):
                emb[i, o] /= wsum
            for o in range(k):
                for a in range(d):
                    demb[i, a, o] = (demb[i, a, o] - dwsum[a] * emb[i, o]) / wsum
        else:  # outside every kept box: the nearest subdomain alone (as TimeField.embed_np)
            best, s = 1e300, 0
            for j in range(centres.shape[0]):
                d2 = 0.0
                for a in range(d):
                    d2 += (x[a] - centres[j, a]) ** 2
                if d2 < best:
                    best, s = d2, j
            _encode(x, s, box_lo, box_hi, freqs, Ws, bs, omega, phi, dphi)
            for o in range(k):
                emb[i, o] = phi[o]
                for a in range(d):
                    demb[i, a, o] = dphi[a, o]
    return emb, demb


@njit(cache=True)
def _time_grads(es, des, eg, deg, alpha, beta):
    """Eq. 6 and its gradients at both ends from embeddings ``[N, k]`` and Jacobians ``[N, d, k]``."""
    n, k = es.shape
    d = des.shape[1]
    t = np.empty(n)
    gs = np.zeros((n, d))
    gg = np.zeros((n, d))
    e = np.empty(k)
    for i in range(n):
        zmax = -1e300
        for o in range(k):
            e[o] = beta * abs(es[i, o] - eg[i, o])
            zmax = max(zmax, e[o])
        tot = 0.0
        for o in range(k):
            e[o] = math.exp(e[o] - zmax)
            tot += e[o]
        t[i] = alpha * (math.log(tot) + zmax - math.log(k))
        for o in range(k):
            diff = es[i, o] - eg[i, o]
            sgn = 1.0 if diff > 0 else (-1.0 if diff < 0 else 0.0)
            coef = alpha * beta * e[o] / tot * sgn
            for a in range(d):
                gs[i, a] += coef * des[i, a, o]
                gg[i, a] -= coef * deg[i, a, o]
    return t, gs, gg


@njit(cache=True)
def time_pair(ea, eb, alpha, beta):
    """Eq. 6 for one pair of embeddings ``[k]`` (compiled twin of ``TimeField.time_from_embeddings_np``)."""
    k = ea.shape[0]
    zmax = -1e300
    for o in range(k):
        zmax = max(zmax, beta * abs(ea[o] - eb[o]))
    tot = 0.0
    for o in range(k):
        tot += math.exp(beta * abs(ea[o] - eb[o]) - zmax)
    return alpha * (math.log(tot) + zmax - math.log(k))


@njit(cache=True)
def _both(qs, qg, lo, cell, counts, half, kind, sigma, power, grid_to_kept, strides, centres, box_lo, box_hi,
          freqs, Ws, bs, omega, k, alpha, beta):
    """Embeddings of both ends and eq. 6 with its gradients, in one compiled call."""
    es, des = _embed(qs, lo, cell, counts, half, kind, sigma, power, grid_to_kept, strides, centres, box_lo, box_hi,
                     freqs, Ws, bs, omega, k)
    eg, deg = _embed(qg, lo, cell, counts, half, kind, sigma, power, grid_to_kept, strides, centres, box_lo, box_hi,
                     freqs, Ws, bs, omega, k)
    return _time_grads(es, des, eg, deg, alpha, beta)


def flat_grid(grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A grid as the compiled interpolation takes it: flat values, shape and row-major strides (``int64``)."""
    grid = np.ascontiguousarray(grid, dtype=float)
    shape = np.asarray(grid.shape, np.int64)
    strides = np.asarray([int(np.prod(shape[a + 1:])) for a in range(grid.ndim)], np.int64)
    return grid.reshape(-1), shape, strides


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
def clearance_batch(X, grid, shape, gstrides, origin, res):
    """:func:`_clearance` at every row of ``X [n, d]``: values ``[n]`` and gradients ``[n, d]``."""
    n, d = X.shape
    vals = np.empty(n)
    grads = np.empty((n, d))
    g = np.empty(d)
    for i in range(n):
        vals[i] = _clearance(X[i], grid, shape, gstrides, origin, res, g)
        grads[i] = g
    return vals, grads


@njit(cache=True)
def motion_time_batch(A, B, cap, step, grid, shape, gstrides, origin, res, radius, d_min, d_max, s_const):
    """Compiled twin of :func:`fbnt_ompl.field.speed.motion_time` for the motions ``A[i] -> B[i]`` (``[n, d]``):
    trapezoid rule of 1/S* at pieces of at most ``step`` metres, S* from the signed distance ``grid`` (flat, cell
    centres, interpolated as :func:`_clearance`) with the TSDF constants; returns seconds ``[n]``, or ``cap[i]``
    as soon as the integral reaches it (``min(time, cap)``: a motion through a wall stops early)."""
    n, d = A.shape
    out = np.empty(n)
    g = np.empty(d)
    p = np.empty(d)
    for i in range(n):
        length = 0.0
        for a in range(d):
            length += (B[i, a] - A[i, a]) ** 2
        length = math.sqrt(length)
        if length == 0.0:
            out[i] = 0.0
            continue
        m = max(1, int(math.ceil(length / step)))
        piece = length / m
        total = 0.0
        out[i] = -1.0
        for j in range(m + 1):
            f = j / m
            for a in range(d):
                p[a] = A[i, a] + f * (B[i, a] - A[i, a])
            c = _clearance(p, grid, shape, gstrides, origin, res, g) - radius
            c = min(max(c, d_min), d_max)
            t = s_const / d_max * c
            inv = 1.0 / (t * t * (2.0 - t) * (2.0 - t))
            total += 0.5 * inv if j == 0 or j == m else inv
            if piece * total >= cap[i]:
                out[i] = cap[i]
                break
        if out[i] < 0.0:
            out[i] = piece * total
    return out


@njit(cache=True)
def _guard(x, guard, grid, shape, gstrides, origin, res, grad):
    """Push ``x [d]`` in place up the clearance gradient until its clearance is at least ``guard`` (3 tries)."""
    for _ in range(3):
        c = _clearance(x, grid, shape, gstrides, origin, res, grad)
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
                trace_g, rec, guard, cgrid, cshape, cstrides, corigin, cres):
    """One step of eq. 9 for the queries ``idx`` whose gradients are ``gs, gg [len(idx), d]``, in place.

    ``moves [n]``: 0 moves both ends (bidirectional), 1 only the start, 2 only the goal.
    Each end moves ``step * grad T / |grad T|^2`` (``gamma S^2 grad T``, i.e. ``step * S`` metres),
    capped at ``max_move``, then (when ``guard`` is finite) pushed up the clearance grid ``cgrid`` until its
    clearance is at least ``guard`` metres; a query stops when its ends are closer than ``tol``, or (stalled) when
    their distance has not dropped below ``best`` by ``step`` for ``patience`` steps (``since`` counts
    them; both carry over between calls). The new points go to ``trace_* [n, m, d]`` at ``rec [n]`` (advanced).
    """
    d = qs.shape[1]
    cg = np.empty(d)
    use_guard = guard > -math.inf
    for j in range(len(idx)):
        i = idx[j]
        for end in range(2):
            if moves[i] == 2 - end:  # 1: only the start moves, 2: only the goal
                continue
            g = gs[j] if end == 0 else gg[j]
            g2 = 1e-12
            for a in range(d):
                g2 += g[a] * g[a]
            ln = step * math.sqrt(g2 - 1e-12) / g2  # |move| = step |g| / |g|^2
            cap = min(1.0, max_move / max(ln, 1e-12))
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


@njit(cache=True)
def _descend(qs, qg, active, moves, steps, best, since, patience, n_steps, step, tol, max_move, trace_s, trace_g,
             guard, cgrid, cshape, cstrides, corigin, cres, lo, cell,
             counts, half, kind, sigma, power, grid_to_kept, strides, centres, box_lo, box_hi, freqs, Ws, bs, omega, k,
             alpha, beta):
    """Up to ``n_steps`` of :func:`step_update` for the ``active`` queries, gradients from this field, in place;
    returns how many points each query recorded in ``trace_* [n, n_steps, d]``."""
    n, d = qs.shape
    rec = np.zeros(n, np.int64)
    for _ in range(n_steps):
        idx = np.nonzero(active)[0]
        if len(idx) == 0:
            break
        _, gs, gg = _both(qs[idx], qg[idx], lo, cell, counts, half, kind, sigma, power, grid_to_kept, strides,
                          centres, box_lo, box_hi, freqs, Ws, bs, omega, k, alpha, beta)
        step_update(qs, qg, idx, gs, gg, active, moves, steps, best, since, patience, step, tol, max_move, trace_s,
                    trace_g, rec, guard, cgrid, cshape, cstrides, corigin, cres)
    return rec


def _NO_GUARD(d: int) -> tuple:  # noqa: N802 - arguments of _descend that switch the guard off
    return (-math.inf, np.zeros(1), np.ones(d, np.int64), np.ones(d, np.int64), np.zeros(d), 1.0)


def run_descent(kernel, field_args: tuple, qs: np.ndarray, qg: np.ndarray, active: np.ndarray, steps: np.ndarray,
                best: np.ndarray, since: np.ndarray, patience: int, n_steps: int, step: float, tol: float,
                max_move: float, guard=None, moves: np.ndarray | None = None) -> tuple[list, list]:
    """Call a compiled descent ``kernel`` (a field's ``_descend``, whose last arguments are ``field_args``) and
    split its traces per query: the body of every twin's ``descend`` (see :meth:`FastField.descend`)."""
    n, d = qs.shape
    ts = np.empty((n, n_steps, d))
    tg = np.empty((n, n_steps, d))
    g = guard.compiled_args(d) if guard is not None else _NO_GUARD(d)
    moves = np.zeros(n, np.int64) if moves is None else np.asarray(moves, np.int64)
    rec = kernel(qs, qg, active, moves, steps, best, since, int(patience), int(n_steps), float(step), float(tol),
                 float(max_move), ts, tg, *g, *field_args)
    return [ts[i, : rec[i]] for i in range(n)], [tg[i, : rec[i]] for i in range(n)]


class FastField:
    """Compiled twin of a :class:`TimeField` for inference: same values as ``embed_np``/``both_grads``.

    Build it after training (it copies the weights); the first call compiles (cached on disk by numba).
    """

    def __init__(self, model: TimeField):
        dec, enc, cfg = model.dec, model.encoders, model.cfg
        params = enc.numpy_params()
        self.model = model
        self.dim = model.dim
        self.k = int(cfg.model.embedding)
        self.alpha, self.beta = float(cfg.model.alpha), float(cfg.model.beta)
        Ws, bs = List(), List()
        for w in params["W"]:
            Ws.append(np.ascontiguousarray(w))
        for b in params["b"]:
            bs.append(np.ascontiguousarray(b))
        self._args = (np.asarray(dec.lo, float), np.asarray(dec.cell, float), np.asarray(dec.counts, np.int64),
                      float(0.5 + dec.overlap), _KINDS[dec.window], float(dec.sigma), float(dec.power),
                      np.asarray(dec.grid_to_kept, np.int64), np.asarray(dec._strides, np.int64),
                      np.asarray(dec.centres, float), np.asarray(dec.box_lo, float), np.asarray(dec.box_hi, float),
                      np.ascontiguousarray(params["freqs"]), Ws, bs, float(params["omega"]), self.k)

    def embed_np(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Embedding ``[N, k]`` and Jacobian ``[N, d, k]`` (per metre) at points ``x [N, d]`` in metres."""
        return _embed(np.ascontiguousarray(np.atleast_2d(x), dtype=float), *self._args)

    def both_grads(self, qs: np.ndarray, qg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``T [N]``, ``dT/dqs [N, d]`` and ``dT/dqg [N, d]`` (as :meth:`TimeField.both_grads`)."""
        qs = np.ascontiguousarray(np.atleast_2d(qs), dtype=float)
        qg = np.ascontiguousarray(np.atleast_2d(qg), dtype=float)
        return _both(qs, qg, *self._args, self.alpha, self.beta)

    def descend(self, qs: np.ndarray, qg: np.ndarray, active: np.ndarray, steps: np.ndarray, best: np.ndarray,
                since: np.ndarray, patience: int, n_steps: int, step: float, tol: float,
                max_move: float, guard=None, moves: np.ndarray | None = None) -> tuple[list, list]:
        """Up to ``n_steps`` descent steps in place on ``qs, qg [n, d]``; returns the new trace points of each end.

        ``active``, ``steps``, ``best`` (closest distance of the two ends so far) and ``since`` (steps without
        progress) ``[n]`` are updated in place. The traces are lists of ``[m_i, d]`` arrays. ``guard`` is an
        optional :class:`~fbnt_ompl.field.descent.ClearanceGuard`; ``moves [n]`` which ends move (0 both,
        1 the start, 2 the goal; default both).
        """
        return run_descent(_descend, (*self._args, self.alpha, self.beta), qs, qg, active, steps, best, since,
                           patience, n_steps, step, tol, max_move, guard, moves)

    def time_and_grad(self, q: np.ndarray, q_other: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``T(q, q_other) [N]`` and ``dT/dq [N, d]``."""
        t, g, _ = self.both_grads(q, q_other)
        return t, g

    def time_from_embeddings_np(self, ea: np.ndarray, eb: np.ndarray) -> np.ndarray:
        """Eq. 6 on embeddings (delegates to the model)."""
        return self.model.time_from_embeddings_np(ea, eb)
