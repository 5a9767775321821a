"""Numpy inference of an FB-NTFields field through its compiled twin: eq. 6 on embeddings, the embedding with its
Jacobian, ``T`` and its gradients (:class:`FBNTInference`, mixed into the torch module
:class:`~fbnt_ompl.field.fbnt.TimeField` and into the torch-free :class:`~fbnt_ompl.field.frozen.FrozenField` alike, so
both answer with the same code), and the encoders' weights in the twin's layout (:func:`encoder_params`)."""

from __future__ import annotations

import math

import numpy as np


def encoder_params(state: dict, omega: float) -> dict:
    """One level's subdomain encoders as the compiled twin takes them, from their state (``freqs``, ``weights.i``,
    ``biases.i``: tensors or arrays): float64 frequencies ``[n_sub, d, p]``, weights ``W [n_sub, in, out]`` and biases
    ``b [n_sub, out]`` per layer, and ``omega``."""
    n = sum(1 for k in state if k.startswith("weights."))
    return {"freqs": np.asarray(state["freqs"], np.float64),
            "W": [np.asarray(state[f"weights.{i}"], np.float64) for i in range(n)],
            "b": [np.asarray(state[f"biases.{i}"], np.float64)[:, 0, :] for i in range(n)],
            "omega": float(omega)}


class FBNTInference:
    """Numpy inference of an fbnt field through its compiled twin ``fast`` (mixed into both fbnt classes)."""

    cfg: object

    def time_from_embeddings_np(self, ea: np.ndarray, eb: np.ndarray) -> np.ndarray:
        """Eq. 6 (time generator) on embeddings ``[..., k]`` (no autograd); returns ``[...]``; with
        ``ModelConfig.groups`` G > 1 the mean over G groups of coordinates, times G."""
        m = self.cfg.model
        z = m.beta * np.abs(np.asarray(ea) - np.asarray(eb))  # [..., k]
        z = z.reshape(*z.shape[:-1], m.groups, z.shape[-1] // m.groups)  # [..., G, k / G]
        zmax = z.max(-1, keepdims=True)
        lse = np.log(np.exp(z - zmax).sum(-1)) + zmax[..., 0]  # [..., G]
        return m.alpha / m.groups * (lse - math.log(z.shape[-1])).sum(-1)

    def embed_np(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Embedding ``[N, k]`` and its Jacobian ``[N, d, k]`` (per metre) at points ``x [N, d]``; compiled, no
        autograd."""
        return self.fast.embed_np(np.asarray(x, float))

    def time_and_grad(self, q: np.ndarray, q_other: np.ndarray, chunk: int = 4096) -> tuple[np.ndarray, np.ndarray]:
        """Fast inference: ``T(q, q_other) [N]`` and ``dT/dq [N, d]`` (per metre) for points ``[N, d]`` in metres.

        No autograd graph (compiled, float64, forward-mode derivatives through windows, Fourier features
        and sine layers). ``S(q) = 1 / |dT/dq|``. By symmetry ``time_and_grad(q_other, q)`` gives the
        gradient at the other end. Points outside every kept box use the nearest subdomain alone.
        """
        q = np.atleast_2d(np.asarray(q, float))
        qo = np.atleast_2d(np.asarray(q_other, float))
        if len(q) > chunk:
            parts = [self.time_and_grad(q[i:i + chunk], qo[i:i + chunk], chunk) for i in range(0, len(q), chunk)]
            return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
        t, grad, _ = self.both_grads(q, qo)
        return t, grad

    def both_grads(self, qs: np.ndarray, qg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``T [N]``, ``dT/dqs [N, d]`` and ``dT/dqg [N, d]`` from one embedding pass (for path descent; compiled)."""
        return self.fast.both_grads(qs, qg)
