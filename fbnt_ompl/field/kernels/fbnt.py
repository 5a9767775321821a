"""Compiled inference of a trained field for the planner's hot loop (numba, no autograd, float64).

:class:`FastField` evaluates exactly what :meth:`TimeField.embed_np` / :meth:`TimeField.both_grads`
evaluate - separable windows over the candidate boxes (at most 2^d per point), Fourier features,
sine layers with forward-mode tangents, window-weighted average (paper Sec. III-B/C), the coarse level's blend
added when the field has one, eq. 6 - in one compiled loop, so a descent step for two points costs microseconds
instead of ~60 numpy calls.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fbnt_ompl.field.kernels.common import run_descent, step_update
from fbnt_ompl.field.kernels.trig import sincos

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


def window_args(dec) -> tuple:
    """The compiled window arguments of a :class:`~fbnt_ompl.field.decomposition.Decomposition`, in the order
    :func:`window_sums` and :func:`_embed` take them: grid origin, cell sizes, cell counts, box half-width in cells,
    window kind, sigma, power, kept index per grid cell, grid strides."""
    return (np.asarray(dec.lo, float), np.asarray(dec.cell, float), np.asarray(dec.counts, np.int64),
            float(0.5 + dec.overlap), _KINDS[dec.window], float(dec.sigma), float(dec.power),
            np.asarray(dec.grid_to_kept, np.int64), np.asarray(dec._strides, np.int64))


@njit(cache=True)
def _corner(c, cells, pv, counts, strides):
    """Corner ``c`` (bit a: the second candidate cell on axis a) of a point's candidate cells ``cells [d, 2]``: its
    flat grid index and the product of its per-axis window values ``pv [d, 2]``; ``(-1, 0)`` off the grid."""
    flat = 0
    w = 1.0
    for a in range(cells.shape[0]):
        b = (c >> a) & 1
        ci = cells[a, b]
        if ci < 0 or ci >= counts[a]:
            return -1, 0.0
        flat += ci * strides[a]
        w *= pv[a, b]
    return flat, w


@njit(cache=True)
def window_sums(X, lo, cell, counts, half, kind, sigma, power, grid_to_kept, strides):
    """Sum of the raw windows of the kept boxes at points ``X [N, d]`` -> ``[N]`` (the value part of
    :meth:`~fbnt_ompl.field.decomposition.Decomposition.weights_np`, summed; zero: no kept box covers the point)."""
    n, d = X.shape
    out = np.zeros(n)
    cells = np.empty((d, 2), np.int64)
    pv = np.empty((d, 2))
    for i in range(n):
        for a in range(d):
            u = (X[i, a] - lo[a]) / cell[a]
            i0 = min(max(math.floor(u), 0.0), counts[a] - 1.0)
            nb = i0 + 1.0 if u - i0 >= 0.5 else i0 - 1.0
            cells[a, 0] = int(i0)
            cells[a, 1] = int(nb)
            for b in range(2):
                pv[a, b] = _profile((u - cells[a, b] - 0.5) / half, kind, sigma, power)[0]
        for c in range(1 << d):
            flat, w = _corner(c, cells, pv, counts, strides)
            if flat >= 0 and w > 0.0 and grid_to_kept[flat] >= 0:
                out[i] += w
    return out


@njit(cache=True)
def _encode(x, s, box_lo, box_hi, freqs, Ws, bs, omega, phi, dphi, h, a_, z, sz, cz):
    """SIREN of subdomain ``s`` at point ``x [d]``: value into ``phi [k]``, Jacobian into ``dphi [d, k]`` (per metre).
    ``h, a_ [1 + d, width]`` are scratch rows (value and tangents) and ``z, sz, cz [width]`` scratch values (a layer's
    arguments, their sines and cosines, :func:`~.trig.sincos`), at least as wide as every layer; the layers are
    written as loops, as small matrix products are cheaper that way than as BLAS calls."""
    d = x.shape[0]
    p = freqs.shape[2]
    for j in range(p):
        zj = 0.0
        for a in range(d):
            width = box_hi[s, a] - box_lo[s, a]
            zj += ((x[a] - box_lo[s, a]) / width - 0.5) * freqs[s, a, j]
        z[j] = zj * (2.0 * math.pi)
    sincos(z, p, sz, cz)
    for j in range(p):
        h[0, j] = cz[j]
        h[0, p + j] = sz[j]
        for a in range(d):
            dz = 2.0 * math.pi * freqs[s, a, j] / (box_hi[s, a] - box_lo[s, a])
            h[1 + a, j] = -sz[j] * dz
            h[1 + a, p + j] = cz[j] * dz
    n_in = 2 * p
    n = len(Ws)
    for li in range(n):
        W = Ws[li][s]  # [in, out]
        b = bs[li][s]
        out = W.shape[1]
        for r in range(1 + d):
            for o in range(out):
                a_[r, o] = b[o] if r == 0 else 0.0
            for i in range(n_in):
                hv = h[r, i]
                for o in range(out):
                    a_[r, o] += hv * W[i, o]
        if li < n - 1:
            for o in range(out):
                z[o] = omega * a_[0, o]
            sincos(z, out, sz, cz)
            for o in range(out):
                c = omega * cz[o]
                for r in range(1, 1 + d):
                    a_[r, o] *= c
                a_[0, o] = sz[o]
        h, a_ = a_, h
        n_in = out
    for o in range(n_in):
        phi[o] = h[0, o]
        for a in range(d):
            dphi[a, o] = h[1 + a, o]


@njit(cache=True)
def _widest(freqs, Ws) -> int:
    """The widest layer of a level's SIRENs (the Fourier features' 2p columns or a layer's outputs)."""
    w = 2 * freqs.shape[2]
    for W in Ws:
        w = max(w, W.shape[2])
    return w


@njit(cache=True)
def _scratch(d, k, freqs, Ws):
    """The scratch arrays of :func:`_embed_into` for points of ``d`` dimensions and a level's SIRENs (``freqs``,
    ``Ws``) of embedding ``k``, made once per call of :func:`_embed` or per descent."""
    width = _widest(freqs, Ws)
    return (np.empty(k), np.empty((d, k)),  # a SIREN's value [k] and Jacobian [d, k]
            np.empty((d, 2), np.int64), np.empty((d, 2)), np.empty((d, 2)),  # window cells, profiles, derivatives
            np.empty(d), np.empty(d),  # a window's gradient, the windows' gradient sum
            np.empty((1 + d, width)), np.empty((1 + d, width)),  # [1 + d, width] the SIREN's scratch rows
            np.empty(width), np.empty(width), np.empty(width))  # [width] a layer's arguments, sines, cosines


@njit(cache=True)
def _embed(X, lo, cell, counts, half, kind, sigma, power, grid_to_kept, strides, centres, box_lo, box_hi,
           freqs, Ws, bs, omega, k):
    """Embeddings ``[N, k]`` and Jacobians ``[N, d, k]`` of points ``X [N, d]``."""
    n, d = X.shape
    emb = np.empty((n, k))
    demb = np.empty((n, d, k))
    _embed_into(X, emb, demb, _scratch(d, k, freqs, Ws), lo, cell, counts, half, kind, sigma, power, grid_to_kept,
                strides, centres, box_lo, box_hi, freqs, Ws, bs, omega, k)
    return emb, demb


@njit(cache=True)
def _embed_into(X, emb, demb, scratch, lo, cell, counts, half, kind, sigma, power, grid_to_kept, strides, centres,
                box_lo, box_hi, freqs, Ws, bs, omega, k):
    """:func:`_embed` into the first ``N`` rows of ``emb [>= N, k]`` and ``demb [>= N, d, k]``, with the arrays of
    :func:`_scratch` (no allocation)."""
    n, d = X.shape
    phi, dphi, cells, pv, dv, dw, dwsum, h, a_, z, sz, cz = scratch
    for i in range(n):
        for o in range(k):
            emb[i, o] = 0.0
            for a in range(d):
                demb[i, a, o] = 0.0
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
            flat, w = _corner(c, cells, pv, counts, strides)
            if flat < 0 or w <= 0.0:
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
            _encode(x, s, box_lo, box_hi, freqs, Ws, bs, omega, phi, dphi, h, a_, z, sz, cz)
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
            _encode(x, s, box_lo, box_hi, freqs, Ws, bs, omega, phi, dphi, h, a_, z, sz, cz)
            for o in range(k):
                emb[i, o] = phi[o]
                for a in range(d):
                    demb[i, a, o] = dphi[a, o]


@njit(cache=True)
def _embed_levels(X, fine, coarse, two):
    """:func:`_embed` of the subdomains (arguments ``fine``), plus the coarse level's (``coarse``) when ``two``."""
    emb, demb = _embed(X, *fine)
    if two:
        e2, de2 = _embed(X, *coarse)
        emb += e2
        demb += de2
    return emb, demb


@njit(cache=True)
def _embed_levels_into(X, emb, demb, e2, de2, scratch, c_scratch, fine, coarse, two):
    """:func:`_embed_levels` into the first ``N`` rows of ``emb, demb`` (``e2, de2`` hold the coarse level's, the
    scratch arrays each level's :func:`_scratch`): the same operations, no allocation."""
    n = X.shape[0]
    _embed_into(X, emb, demb, scratch, *fine)
    if two:
        _embed_into(X, e2, de2, c_scratch, *coarse)
        for i in range(n):
            for o in range(emb.shape[1]):
                emb[i, o] += e2[i, o]
            for a in range(demb.shape[1]):
                for o in range(demb.shape[2]):
                    demb[i, a, o] += de2[i, a, o]


@njit(cache=True)
def _time_grads(es, des, eg, deg, alpha, beta, groups):
    """Eq. 6 (summed over ``groups`` of coordinates, scaled by 1 / groups) and its gradients at both ends from
    embeddings ``[N, k]`` and Jacobians ``[N, d, k]``."""
    n, k = es.shape
    d = des.shape[1]
    t, gs, gg = np.empty(n), np.empty((n, d)), np.empty((n, d))
    _time_grads_into(es, des, eg, deg, alpha, beta, groups, t, gs, gg, np.empty(k // groups))
    return t, gs, gg


@njit(cache=True)
def _time_grads_into(es, des, eg, deg, alpha, beta, groups, t, gs, gg, e):
    """:func:`_time_grads` of the ``N`` rows of ``es`` into the first ``N`` of ``t [>= N]``, ``gs, gg [>= N, d]``
    (``e [k // groups]`` scratch)."""
    n, k = es.shape
    d = des.shape[1]
    m = k // groups
    scale = alpha / groups
    for i in range(n):
        t[i] = 0.0
        for a in range(d):
            gs[i, a] = 0.0
            gg[i, a] = 0.0
    for i in range(n):
        for g in range(groups):
            zmax = -1e300
            for j in range(m):
                o = g * m + j
                e[j] = beta * abs(es[i, o] - eg[i, o])
                zmax = max(zmax, e[j])
            tot = 0.0
            for j in range(m):
                e[j] = math.exp(e[j] - zmax)
                tot += e[j]
            t[i] += scale * (math.log(tot) + zmax - math.log(m))
            for j in range(m):
                o = g * m + j
                diff = es[i, o] - eg[i, o]
                sgn = 1.0 if diff > 0 else (-1.0 if diff < 0 else 0.0)
                coef = scale * beta * e[j] / tot * sgn
                for a in range(d):
                    gs[i, a] += coef * des[i, a, o]
                    gg[i, a] -= coef * deg[i, a, o]


@njit(cache=True)
def time_pair(ea, eb, alpha, beta, groups):
    """Eq. 6 for one pair of embeddings ``[k]`` (compiled twin of ``TimeField.time_from_embeddings_np``)."""
    k = ea.shape[0]
    m = k // groups
    t = 0.0
    for g in range(groups):
        zmax = -1e300
        for j in range(m):
            zmax = max(zmax, beta * abs(ea[g * m + j] - eb[g * m + j]))
        tot = 0.0
        for j in range(m):
            tot += math.exp(beta * abs(ea[g * m + j] - eb[g * m + j]) - zmax)
        t += math.log(tot) + zmax - math.log(m)
    return alpha / groups * t


@njit(cache=True)
def _embed_two(X, lo, cell, counts, half, kind, sigma, power, grid_to_kept, strides, centres, box_lo, box_hi, freqs,
               Ws, bs, omega, k, c_lo, c_cell, c_counts, c_half, c_kind, c_sigma, c_power, c_grid_to_kept, c_strides,
               c_centres, c_box_lo, c_box_hi, c_freqs, c_Ws, c_bs, c_omega, c_k, two):
    """:func:`_embed_levels` called from Python: the levels' arguments one by one (the ``c_`` ones the coarse
    level's), since the dispatcher types nested tuples of arrays slowly on every call."""
    return _embed_levels(X, (lo, cell, counts, half, kind, sigma, power, grid_to_kept, strides, centres, box_lo,
                             box_hi, freqs, Ws, bs, omega, k),
                         (c_lo, c_cell, c_counts, c_half, c_kind, c_sigma, c_power, c_grid_to_kept, c_strides,
                          c_centres, c_box_lo, c_box_hi, c_freqs, c_Ws, c_bs, c_omega, c_k), two)


@njit(cache=True)
def _both(qs, qg, lo, cell, counts, half, kind, sigma, power, grid_to_kept, strides, centres, box_lo, box_hi, freqs,
          Ws, bs, omega, k, c_lo, c_cell, c_counts, c_half, c_kind, c_sigma, c_power, c_grid_to_kept, c_strides,
          c_centres, c_box_lo, c_box_hi, c_freqs, c_Ws, c_bs, c_omega, c_k, two, alpha, beta, groups):
    """Embeddings of both ends and eq. 6 with its gradients, in one compiled call (arguments as :func:`_embed_two`)."""
    fine = (lo, cell, counts, half, kind, sigma, power, grid_to_kept, strides, centres, box_lo, box_hi, freqs, Ws, bs,
            omega, k)
    coarse = (c_lo, c_cell, c_counts, c_half, c_kind, c_sigma, c_power, c_grid_to_kept, c_strides, c_centres,
              c_box_lo, c_box_hi, c_freqs, c_Ws, c_bs, c_omega, c_k)
    es, des = _embed_levels(qs, fine, coarse, two)
    eg, deg = _embed_levels(qg, fine, coarse, two)
    return _time_grads(es, des, eg, deg, alpha, beta, groups)


@njit(cache=True)
def _descend(qs, qg, active, moves, steps, best, since, patience, n_steps, step, tol, max_move, trace_s, trace_g,
             guard, cgrid, cshape, cstrides, corigin, cres, cstride, lo, cell, counts, half, kind, sigma, power,
             grid_to_kept, strides, centres, box_lo, box_hi, freqs, Ws, bs, omega, k, c_lo, c_cell, c_counts, c_half,
             c_kind, c_sigma, c_power, c_grid_to_kept, c_strides, c_centres, c_box_lo, c_box_hi, c_freqs, c_Ws, c_bs,
             c_omega, c_k, two, alpha, beta, groups):
    """Up to ``n_steps`` of :func:`step_update` for the ``active`` queries, gradients from this field, in place;
    returns how many points each query recorded in ``trace_* [n, n_steps, d]``."""
    n, d = qs.shape
    rec = np.zeros(n, np.int64)
    fine = (lo, cell, counts, half, kind, sigma, power, grid_to_kept, strides, centres, box_lo, box_hi, freqs, Ws, bs,
            omega, k)
    coarse = (c_lo, c_cell, c_counts, c_half, c_kind, c_sigma, c_power, c_grid_to_kept, c_strides, c_centres,
              c_box_lo, c_box_hi, c_freqs, c_Ws, c_bs, c_omega, c_k)
    # what every step needs, made once: the active queries' ends, their embeddings and T's gradients
    idx = np.empty(n, np.int64)
    qa, qb = np.empty((n, d)), np.empty((n, d))  # [n, d] the active queries' ends
    es, eg, e2 = np.empty((n, k)), np.empty((n, k)), np.empty((n, k))
    des, deg, de2 = np.empty((n, d, k)), np.empty((n, d, k)), np.empty((n, d, k))
    scratch, c_scratch = _scratch(d, k, freqs, Ws), _scratch(d, c_k, c_freqs, c_Ws)
    t, gs, gg, e = np.empty(n), np.empty((n, d)), np.empty((n, d)), np.empty(k // groups)
    for _ in range(n_steps):
        m = 0
        for i in range(n):
            if active[i]:
                idx[m] = i
                for a in range(d):
                    qa[m, a] = qs[i, a]
                    qb[m, a] = qg[i, a]
                m += 1
        if m == 0:
            break
        _embed_levels_into(qa[:m], es, des, e2, de2, scratch, c_scratch, fine, coarse, two)
        _embed_levels_into(qb[:m], eg, deg, e2, de2, scratch, c_scratch, fine, coarse, two)
        _time_grads_into(es[:m], des[:m], eg[:m], deg[:m], alpha, beta, groups, t, gs, gg, e)
        step_update(qs, qg, idx[:m], gs[:m], gg[:m], active, moves, steps, best, since, patience, step, tol, max_move,
                    trace_s, trace_g, rec, guard, cgrid, cshape, cstrides, corigin, cres, cstride)
    return rec


class FastField:
    """Compiled twin of a :class:`TimeField` for inference: same values as ``embed_np``/``both_grads``.

    Build it after training (it copies the weights); the first call compiles (cached on disk by numba).
    """

    def __init__(self, model):
        cfg = model.cfg
        self.model = model
        self.dim = model.dim
        self.k = int(cfg.model.embedding)
        self.alpha, self.beta = float(cfg.model.alpha), float(cfg.model.beta)
        self.groups = int(cfg.model.groups)
        levels = [self._level_args(dec, enc) for dec, enc in model.levels()]
        # one compiled signature for one or two levels: a field of one level passes its own arguments as the
        # (unused) coarse ones; flat, as the compiled calls take them
        self._args = (*levels[0], *levels[-1], len(levels) == 2)

    def _level_args(self, dec, enc) -> tuple:
        """The compiled arguments of one level: its decomposition and its encoders' weights."""
        params = enc.numpy_params()
        # tuples of arrays (one type per layer count): a numba typed List would compile its methods in every process
        Ws = tuple(np.ascontiguousarray(w) for w in params["W"])
        bs = tuple(np.ascontiguousarray(b) for b in params["b"])
        return (*window_args(dec),
                np.asarray(dec.centres, float), np.asarray(dec.box_lo, float), np.asarray(dec.box_hi, float),
                np.ascontiguousarray(params["freqs"]), Ws, bs, float(params["omega"]), self.k)

    def embed_np(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Embedding ``[N, k]`` and Jacobian ``[N, d, k]`` (per metre) at points ``x [N, d]`` in metres."""
        return _embed_two(np.ascontiguousarray(np.atleast_2d(x), dtype=float), *self._args)

    def both_grads(self, qs: np.ndarray, qg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``T [N]``, ``dT/dqs [N, d]`` and ``dT/dqg [N, d]`` (as :meth:`TimeField.both_grads`)."""
        qs = np.ascontiguousarray(np.atleast_2d(qs), dtype=float)
        qg = np.ascontiguousarray(np.atleast_2d(qg), dtype=float)
        return _both(qs, qg, *self._args, self.alpha, self.beta, self.groups)

    def descend(self, qs: np.ndarray, qg: np.ndarray, active: np.ndarray, steps: np.ndarray, best: np.ndarray,
                since: np.ndarray, patience: int, n_steps: int, step: float, tol: float,
                max_move: float, guard=None, moves: np.ndarray | None = None) -> tuple[list, list]:
        """Up to ``n_steps`` descent steps in place on ``qs, qg [n, d]``; returns the new trace points of each end.

        ``active``, ``steps``, ``best`` (closest distance of the two ends so far) and ``since`` (steps without
        progress) ``[n]`` are updated in place. The traces are lists of ``[m_i, d]`` arrays. ``guard`` is an
        optional :class:`~fbnt_ompl.descent.descent.ClearanceGuard`; ``moves [n]`` which ends move (0 both,
        1 the start, 2 the goal; default both).
        """
        return run_descent(_descend, (*self._args, self.alpha, self.beta, self.groups), qs, qg, active, steps, best,
                           since, patience, n_steps, step, tol, max_move, guard, moves)

    def time_and_grad(self, q: np.ndarray, q_other: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``T(q, q_other) [N]`` and ``dT/dq [N, d]``."""
        t, g, _ = self.both_grads(q, q_other)
        return t, g

    def time_from_embeddings_np(self, ea: np.ndarray, eb: np.ndarray) -> np.ndarray:
        """Eq. 6 on embeddings (delegates to the model)."""
        return self.model.time_from_embeddings_np(ea, eb)
