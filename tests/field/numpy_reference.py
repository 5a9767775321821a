"""The slow numpy reference of the compiled inference (:mod:`fbnt_ompl.field.kernels.fbnt`): the same embedding, Jacobian
and time gradients written with array operations, for tests to check the compiled path against."""

from __future__ import annotations

import math

import numpy as np


def encode_np_with_tangent(params: dict, xhat: np.ndarray, jac: np.ndarray,
                           sub: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forward-mode evaluation without autograd: embeddings and their spatial Jacobians.

    ``xhat [P, d]`` normalised coordinates in subdomain ``sub [P]``, ``jac [P, d]`` the diagonal of
    d xhat / d q (1 / box width, per metre). Returns ``phi [P, k]`` and ``dphi [P, d, k]`` (per metre),
    carrying value and the ``d`` tangents through the Fourier features and sine layers together.
    """
    c = params["freqs"][sub]  # [P, d, p]
    p = c.shape[-1]
    d = xhat.shape[1]
    z = 2 * np.pi * (xhat[:, :, None] * c).sum(1)  # [P, p]
    dz = (2 * np.pi) * c * jac[:, :, None]  # [P, d, p]
    cz, sz = np.cos(z), np.sin(z)
    h = np.empty((len(sub), 1 + d, 2 * p))  # row 0 = value, rows 1.. = d/dq_j
    h[:, 0, :p] = cz
    h[:, 0, p:] = sz
    h[:, 1:, :p] = -sz[:, None, :] * dz
    h[:, 1:, p:] = cz[:, None, :] * dz
    n = len(params["W"])
    om = params["omega"]
    for li in range(n):
        a = np.matmul(h, params["W"][li][sub])  # [P, 1+d, out]: value row and d tangent rows
        a[:, 0, :] += params["b"][li][sub]
        if li < n - 1:
            v = om * a[:, 0, :]
            a[:, 1:, :] *= (om * np.cos(v))[:, None, :]
            a[:, 0, :] = np.sin(v)
        h = a
    return h[:, 0, :], h[:, 1:, :]


def embed_np(model, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Embedding ``[N, k]`` and its Jacobian ``[N, d, k]`` (per metre) of ``model`` at points ``x [N, d]`` (the sum
    over its levels)."""
    parts = [_level_np(dec, enc, x) for dec, enc in model.levels()]
    return sum(p[0] for p in parts), sum(p[1] for p in parts)


def _level_np(dec, enc, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One level's blended embedding ``[N, k]`` and Jacobian ``[N, d, k]``."""
    x = np.asarray(x, float)
    params = enc.numpy_params()
    idx, w, dw = dec.weights_np(x)  # [N, K], [N, K], [N, K, d]
    wsum = w.sum(1)  # [N]
    bad = wsum <= 0
    if bad.any():
        idx[bad, 0] = dec.nearest(x[bad])
        w[bad] = 0.0
        w[bad, 0] = 1.0
        dw[bad] = 0.0
        wsum = w.sum(1)
    n, kk = idx.shape
    sub = idx.reshape(-1)  # [P = N K]
    xp = np.repeat(x, kk, axis=0)  # [P, d]
    width = dec.box_hi[sub] - dec.box_lo[sub]  # [P, d]
    xhat = (xp - dec.box_lo[sub]) / width - 0.5
    phi, dphi = encode_np_with_tangent(params, xhat, 1.0 / width, sub)  # [P, k], [P, d, k]
    k = phi.shape[-1]
    phi = phi.reshape(n, kk, k)
    dphi = dphi.reshape(n, kk, dec.dim, k)
    wn = w / wsum[:, None]  # [N, K]
    dwn = (dw - wn[..., None] * dw.sum(1, keepdims=True)) / wsum[:, None, None]  # [N, K, d]
    emb = (wn[..., None] * phi).sum(1)  # [N, k]
    demb = (wn[:, :, None, None] * dphi).sum(1) + np.matmul(dwn.transpose(0, 2, 1), phi)  # [N, d, k]
    return emb, demb


def both_grads(model, qs: np.ndarray, qg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``T [N]``, ``dT/dqs [N, d]`` and ``dT/dqg [N, d]`` of ``model`` (eq. 6 and its gradient)."""
    qs = np.atleast_2d(np.asarray(qs, float))
    qg = np.atleast_2d(np.asarray(qg, float))
    n = len(qs)
    emb, demb = embed_np(model, np.concatenate([qs, qg], 0))
    delta = emb[:n] - emb[n:]
    a, b, groups = model.cfg.model.alpha, model.cfg.model.beta, model.cfg.model.groups
    k = delta.shape[1]
    z = b * np.abs(delta).reshape(n, groups, k // groups)  # [N, G, k / G]
    zmax = z.max(2, keepdims=True)
    e = np.exp(z - zmax)
    se = e.sum(2, keepdims=True)
    t = a / groups * (np.log(se[..., 0]) + zmax[..., 0] - math.log(k // groups)).sum(1)
    coef = (a / groups * b * (e / se)).reshape(n, k) * np.sign(delta)  # [N, k]
    return t, np.einsum("nk,ndk->nd", coef, demb[:n]), -np.einsum("nk,ndk->nd", coef, demb[n:])
