"""Compiled inference of a single-network field (NTFields, P-NTFields) for the planner's hot loop (numba).

:class:`SingleFastField` evaluates what :meth:`SingleNetField.time <fbnt_ompl.field.single.SingleNetField.time>`
evaluates - Fourier features, the encoder's linear layers and residual blocks, the symmetric operator,
the generator, ``tau = sigmoid(0.1 y)``, ``T = |qs - qg| / tau`` - in float64 with forward-mode tangents
(``d`` per end through the encoder, ``2d`` through the generator), so ``T`` and both gradients come
out of one compiled pass and a descent step costs microseconds instead of an autograd call. The
descent applies the same compiled step as FB-NTFields' (:func:`~fbnt_ompl.field.kernels.common.step_update`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fbnt_ompl.field.kernels.common import run_descent, step_update

_ACTS = {"elu": 0, "softplus": 1}
_SYMS = {"max": 0, "smooth": 1}


@njit(cache=True)
def _act(h, kind, sharp):
    """Activation in place on rows ``h [1 + m, n]``: row 0 the values, rows 1.. their tangents."""
    for o in range(h.shape[1]):
        a = h[0, o]
        if kind == 0:  # ELU
            if a > 0:
                v, dv = a, 1.0
            else:
                e = math.exp(a)
                v, dv = e - 1.0, e
        else:  # Softplus(beta=sharp), linear above beta a > 20 as torch's
            z = sharp * a
            if z > 20.0:
                v, dv = a, 1.0
            else:
                v = math.log1p(math.exp(z)) / sharp
                dv = 1.0 / (1.0 + math.exp(-z))
        h[0, o] = v
        for r in range(1, h.shape[0]):
            h[r, o] *= dv


@njit(cache=True)
def _linear(h, W, b):
    """``h [1 + m, in]`` through ``y = W x + b`` (``W [out, in]``): values get the bias, tangents do not."""
    y = h @ W.T  # [1 + m, out]
    for o in range(y.shape[1]):
        y[0, o] += b[o]
    return y


@njit(cache=True)
def _encode(x, centre, length, freqs, n_fourier, Ws, bs, n_blocks, act, sharp):
    """Features ``[1 + d, h]`` of point ``x [d]`` (metres): row 0 the values, row 1 + a the derivative in x_a."""
    d = x.shape[0]
    if n_fourier > 0:
        h = np.zeros((1 + d, 2 * n_fourier))
        for j in range(n_fourier):
            z = 0.0
            for a in range(d):
                z += (x[a] - centre[a]) / length * freqs[a, j]
            z *= 2.0 * math.pi
            s, c = math.sin(z), math.cos(z)
            h[0, j] = s
            h[0, n_fourier + j] = c
            for a in range(d):
                dz = 2.0 * math.pi * freqs[a, j] / length
                h[1 + a, j] = c * dz
                h[1 + a, n_fourier + j] = -s * dz
    else:
        h = np.zeros((1 + d, d))
        for a in range(d):
            h[0, a] = (x[a] - centre[a]) / length
            h[1 + a, a] = 1.0 / length
    h = _linear(h, Ws[0], bs[0])
    _act(h, act, sharp)
    for k in range(n_blocks):
        res = h
        h = _linear(h, Ws[1 + 2 * k], bs[1 + 2 * k])
        _act(h, act, sharp)
        h = _linear(h, Ws[2 + 2 * k], bs[2 + 2 * k]) + res
        _act(h, act, sharp)
    return _linear(h, Ws[1 + 2 * n_blocks], bs[1 + 2 * n_blocks])


@njit(cache=True)
def _both(qs, qg, centre, length, freqs, n_fourier, eWs, ebs, n_enc, gWs, gbs, n_gen, gen_in, act, sym, sharp):
    """``T [N]``, ``dT/dqs [N, d]``, ``dT/dqg [N, d]`` of pairs ``qs, qg [N, d]`` (metres)."""
    n, d = qs.shape
    t = np.empty(n)
    gs = np.empty((n, d))
    gg = np.empty((n, d))
    for i in range(n):
        fs = _encode(qs[i], centre, length, freqs, n_fourier, eWs, ebs, n_enc, act, sharp)  # [1 + d, h]
        fg = _encode(qg[i], centre, length, freqs, n_fourier, eWs, ebs, n_enc, act, sharp)
        h = fs.shape[1]
        x = np.zeros((1 + 2 * d, 2 * h))  # tangents: rows 1..d in qs, rows d+1..2d in qg
        for o in range(h):
            a, b = fs[0, o], fg[0, o]
            if sym == 0:  # exact max and min
                ws = 1.0 if a > b else (0.5 if a == b else 0.0)
                x[0, o] = max(a, b)
                x[0, h + o] = min(a, b)
                vs = 1.0 - ws
            else:  # log-sum-exp max and min with sharpness ``sharp``
                m = max(a, b)
                ea, eb = math.exp(sharp * (a - m)), math.exp(sharp * (b - m))
                x[0, o] = m + math.log(ea + eb) / sharp
                ws = ea / (ea + eb)
                mn = min(a, b)
                fa, fb = math.exp(-sharp * (a - mn)), math.exp(-sharp * (b - mn))
                x[0, h + o] = mn - math.log(fa + fb) / sharp
                vs = fa / (fa + fb)
            for r in range(d):
                x[1 + r, o] = ws * fs[1 + r, o]
                x[1 + d + r, o] = (1.0 - ws) * fg[1 + r, o]
                x[1 + r, h + o] = vs * fs[1 + r, o]
                x[1 + d + r, h + o] = (1.0 - vs) * fg[1 + r, o]
        li = 0
        if gen_in:
            x = _linear(x, gWs[0], gbs[0])
            _act(x, act, sharp)
            li = 1
        for k in range(n_gen):
            res = x
            x = _linear(x, gWs[li], gbs[li])
            _act(x, act, sharp)
            x = _linear(x, gWs[li + 1], gbs[li + 1]) + res
            _act(x, act, sharp)
            li += 2
        x = _linear(x, gWs[li], gbs[li])
        _act(x, act, sharp)
        y = _linear(x, gWs[li + 1], gbs[li + 1])  # [1 + 2d, 1]
        tau = 1.0 / (1.0 + math.exp(-0.1 * y[0, 0]))
        dtau = 0.1 * tau * (1.0 - tau)
        dist2 = 1e-12
        for a in range(d):
            dist2 += (qs[i, a] - qg[i, a]) ** 2
        dist = math.sqrt(dist2)
        t[i] = dist / tau
        for a in range(d):
            u = (qs[i, a] - qg[i, a]) / dist / tau
            gs[i, a] = u - dist / tau ** 2 * dtau * y[1 + a, 0]
            gg[i, a] = -u - dist / tau ** 2 * dtau * y[1 + d + a, 0]
    return t, gs, gg


@njit(cache=True)
def _descend(qs, qg, active, moves, steps, best, since, patience, n_steps, step, tol, max_move, trace_s, trace_g,
             guard, cgrid, cshape, cstrides, corigin, cres, cstride,
             centre, length, freqs, n_fourier, eWs, ebs, n_enc, gWs, gbs, n_gen, gen_in, act, sym, sharp):
    """Up to ``n_steps`` of :func:`~fbnt_ompl.field.kernels.common.step_update` with this field's gradients, in place."""
    n = qs.shape[0]
    rec = np.zeros(n, np.int64)
    for _ in range(n_steps):
        idx = np.nonzero(active)[0]
        if len(idx) == 0:
            break
        _, gs, gg = _both(qs[idx], qg[idx], centre, length, freqs, n_fourier, eWs, ebs, n_enc, gWs, gbs, n_gen,
                          gen_in, act, sym, sharp)
        step_update(qs, qg, idx, gs, gg, active, moves, steps, best, since, patience, step, tol, max_move, trace_s,
                    trace_g, rec, guard, cgrid, cshape, cstrides, corigin, cres, cstride)
    return rec


def _layers(mods) -> tuple:
    """The weights and biases of ``mods`` as two tuples of float64 arrays (tuples, not numba typed Lists: a typed
    List compiles its methods in every process)."""
    Ws = tuple(np.ascontiguousarray(m.weight.detach().cpu().double().numpy()) for m in mods)
    bs = tuple(np.ascontiguousarray(m.bias.detach().cpu().double().numpy()) for m in mods)
    return Ws, bs


class SingleFastField:
    """Compiled twin of a :class:`~fbnt_ompl.field.single.SingleNetField`: same values as its ``time`` and
    autograd gradients, with the descent interface of :class:`~fbnt_ompl.field.kernels.fbnt.FastField`.

    Build it after training (it copies the weights); the first call compiles (cached on disk by numba).
    """

    def __init__(self, model):
        from fbnt_ompl.field.config import SHARPNESS

        net, cfg = model.net, model.cfg.single
        self.model = model
        self.dim = model.dim
        enc = [net.enc_in] + [lin for blk in net.enc_blocks for lin in (blk.l1, blk.l2)] + [net.enc_out]
        gen = ([net.gen_in] if net.gen_in is not None else []) + \
            [lin for blk in net.gen_blocks for lin in (blk.l1, blk.l2)] + [net.gen_mid, net.gen_out]
        eWs, ebs = _layers(enc)
        gWs, gbs = _layers(gen)
        self._args = (model.centre.detach().cpu().double().numpy(), float(model.length),
                      np.ascontiguousarray(net.freqs.detach().cpu().double().numpy()), int(cfg.fourier_features),
                      eWs, ebs, len(net.enc_blocks), gWs, gbs, len(net.gen_blocks), net.gen_in is not None,
                      _ACTS[cfg.activation], _SYMS[cfg.symmetric], float(SHARPNESS))

    def both_grads(self, qs: np.ndarray, qg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``T [N]``, ``dT/dqs [N, d]`` and ``dT/dqg [N, d]`` at points in metres."""
        qs = np.ascontiguousarray(np.atleast_2d(qs), dtype=float)
        qg = np.ascontiguousarray(np.atleast_2d(qg), dtype=float)
        return _both(qs, qg, *self._args)

    def time_and_grad(self, q: np.ndarray, q_other: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``T(q, q_other) [N]`` and ``dT/dq [N, d]``."""
        t, g, _ = self.both_grads(q, q_other)
        return t, g

    def descend(self, qs: np.ndarray, qg: np.ndarray, active: np.ndarray, steps: np.ndarray, best: np.ndarray,
                since: np.ndarray, patience: int, n_steps: int, step: float, tol: float,
                max_move: float, guard=None, moves: np.ndarray | None = None) -> tuple[list, list]:
        """Up to ``n_steps`` descent steps in place (as :meth:`FastField.descend <fbnt_ompl.field.kernels.fbnt.FastField.descend>`)."""
        return run_descent(_descend, self._args, qs, qg, active, steps, best, since, patience, n_steps, step, tol,
                           max_move, guard, moves)
