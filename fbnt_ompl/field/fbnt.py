"""The FB-NTFields time field: global embedding, arrival time T and speed S (paper Sec. III, Eikonal equation, weighted average, time generator).

``Phi(q) = sum_i w_i(q) Phi_i(q) / sum_i w_i(q)`` over the kept subdomains whose box contains ``q``
(weighted average; with a coarse level, ``DecompositionConfig.coarse_width``, plus the same blend over the coarse
level's subdomains), ``T(qs, qg) = alpha (logsumexp(beta |Phi(qs) - Phi(qg)|) - log k)`` (time generator, shifted by the
constant ``alpha log k`` so that ``T(q, q) = 0``; the shift changes no gradient; with ``ModelConfig.groups`` the
sum over groups of coordinates of the same, scaled by 1 / G), and
``S(q) = 1 / |grad_q T|`` (Eikonal equation). T is symmetric by construction.

Training uses :meth:`TimeField.time_and_speed` (autograd, differentiable in the weights).
Planners and reports use :meth:`TimeField.time_and_grad` / :meth:`TimeField.both_grads`: no autograd graph,
forward-mode derivatives in the compiled twin (:class:`~fbnt_ompl.field.kernels.fbnt.FastField`, numba).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.field.decomposition import Decomposition
from fbnt_ompl.field.network import SubdomainEncoders
from fbnt_ompl.field.inference import FBNTInference
from fbnt_ompl.field.representation import FieldFacts


class TimeField(FBNTInference, FieldFacts, nn.Module):
    """Arrival-time field of one map: decomposition + stacked subdomain encoders + symmetric time head (its numpy
    inference, :class:`~fbnt_ompl.field.inference.FBNTInference`, through the compiled twin :attr:`fast`)."""

    def __init__(self, decomposition: Decomposition, cfg: FieldConfig):
        super().__init__()
        self.dec, self.cfg = decomposition, cfg
        self.encoders = SubdomainEncoders(decomposition.n_sub, decomposition.dim, cfg.model)
        coarse = decomposition.coarse
        self.coarse = SubdomainEncoders(coarse.n_sub, coarse.dim, cfg.model, level=1) if coarse is not None else None
        self._fast_cache: tuple | None = None  # (weights key, FastField)

    def n_params(self) -> int:
        """Trainable parameter count (both levels)."""
        return self.encoders.n_params() + (self.coarse.n_params() if self.coarse is not None else 0)

    def levels(self) -> list[tuple[Decomposition, SubdomainEncoders]]:
        """The subdomains and their encoders, then the coarse level's when there is one."""
        out = [(self.dec, self.encoders)]
        if self.coarse is not None:
            out.append((self.dec.coarse, self.coarse))
        return out

    # --- embedding --------------------------------------------------------------------------------
    @staticmethod
    def _normalise(dec: Decomposition, x: torch.Tensor, sub: torch.Tensor) -> torch.Tensor:
        """Eq. 2: ``(q - b_min) / (b_max - b_min) - 0.5`` for points ``[..., d]`` in subdomains ``sub [...]`` of
        ``dec``."""
        lo = dec._t("box_lo", x.device, x.dtype)[sub]
        hi = dec._t("box_hi", x.device, x.dtype)[sub]
        return (x - lo) / (hi - lo) - 0.5

    @staticmethod
    def _pairs(dec: Decomposition, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Active (point, subdomain) pairs of points ``q [N, d]`` in ``dec``: point ids, subdomain ids, normalised
        weights ``[P]``."""
        idx, w = dec.candidates_torch(q)  # [N, 2^d], [N, 2^d]
        wsum = w.sum(1, keepdim=True)  # [N, 1]
        bad = (wsum[:, 0] <= 0)
        if bool(bad.any()):  # not covered by any kept box (inside obstacles / off the map): nearest subdomain, weight 1
            near = torch.as_tensor(dec.nearest(q[bad].detach().cpu().numpy()), device=q.device)
            idx = idx.clone()
            idx[bad, 0] = near
            w = torch.where(bad[:, None] & (torch.arange(w.shape[1], device=q.device) == 0), torch.ones_like(w),
                            torch.where(bad[:, None], torch.zeros_like(w), w))
            wsum = w.sum(1, keepdim=True)
        wn = w / wsum  # [N, 2^d] partition of unity
        mask = w > 0
        point = torch.arange(len(q), device=q.device)[:, None].expand_as(idx)[mask]  # [P]
        return point, idx[mask], wn[mask]

    def embed(self, q: torch.Tensor) -> torch.Tensor:
        """Global embedding ``Phi(q)`` (weighted average, paper Sec. III-C; summed over the levels) of points
        ``q [N, d]`` in metres -> ``[N, k]``, active subdomains only."""
        out = q.new_zeros(len(q), self.cfg.model.embedding)
        for dec, enc in self.levels():
            point, sub, wn = self._pairs(dec, q)
            phi = enc.forward_grouped(self._normalise(dec, q[point], sub), sub)  # [P, k]
            out = out.index_add(0, point, wn[:, None] * phi)  # [N, k]
        return out

    def seam_spread(self, q: torch.Tensor) -> torch.Tensor:
        """``sum_i w_i |Phi_i(q) - Phi(q)|^2`` at points ``q [N, d]`` -> ``[N]``: how far the subdomains' embeddings
        blended at a point disagree (0 where one subdomain covers it). Blending gives ``grad Phi = sum_i w_i grad
        Phi_i + sum_i (grad w_i)(Phi_i - Phi)``; the second term, which the Eikonal loss never sees, grows with it.
        Of the subdomains (the fine level) only."""
        point, sub, wn = self._pairs(self.dec, q)
        phi = self.encoders.forward_grouped(self._normalise(self.dec, q[point], sub), sub)  # [P, k]
        mean = q.new_zeros(len(q), self.cfg.model.embedding).index_add(0, point, wn[:, None] * phi)  # [N, k]
        dev = wn * ((phi - mean[point]) ** 2).sum(-1)  # [P]
        return q.new_zeros(len(q)).index_add(0, point, dev)  # [N]

    def embed_dense(self, q: torch.Tensor) -> torch.Tensor:
        """Same as :meth:`embed` but evaluating every subdomain at every point (reference, slower)."""
        out = 0
        for dec, enc in self.levels():
            w = dec.dense_weights_torch(q)  # [n_sub, N]
            wn = w / w.sum(0, keepdim=True)
            lo = dec._t("box_lo", q.device, q.dtype)[:, None, :]
            hi = dec._t("box_hi", q.device, q.dtype)[:, None, :]
            xhat = (q[None] - lo) / (hi - lo) - 0.5  # [n_sub, N, d]
            phi = enc.forward_dense(xhat)  # [n_sub, N, k]
            out = out + (wn[..., None] * phi).sum(0)  # [N, k]
        return out

    # --- time and speed -----------------------------------------------------------------------------
    def time_from_embeddings(self, ps: torch.Tensor, pg: torch.Tensor) -> torch.Tensor:
        """Eq. 6 on embeddings ``[N, k]`` -> ``T [N]`` (metres of free-space travel); with ``ModelConfig.groups``
        G > 1 the mean over G groups of coordinates, times G (a sum of smooth maxima)."""
        m = self.cfg.model
        z = m.beta * (ps - pg).abs()  # [N, k]
        z = z.reshape(*z.shape[:-1], m.groups, z.shape[-1] // m.groups)  # [N, G, k / G]
        return m.alpha / m.groups * (torch.logsumexp(z, dim=-1) - math.log(z.shape[-1])).sum(-1)

    def time(self, qs: torch.Tensor, qg: torch.Tensor, dense: bool = False) -> torch.Tensor:
        """Arrival time ``T(qs, qg)`` for pairs ``[N, d]`` -> ``[N]``."""
        emb = self.embed_dense if dense else self.embed
        p = emb(torch.cat([qs, qg], 0))  # [2N, k]
        return self.time_from_embeddings(p[: len(qs)], p[len(qs):])

    def time_and_speed(self, qs: torch.Tensor, qg: torch.Tensor, create_graph: bool = True, dense: bool = False,
                       with_grads: bool = False) -> tuple[torch.Tensor, ...]:
        """T ``[N]`` and predicted speeds ``S(qs), S(qg)`` ``[N]`` via autograd (Eikonal equation), differentiable in
        the weights; ``with_grads`` adds ``dT/dqs, dT/dqg [N, d]`` (per metre)."""
        qs = qs.detach().requires_grad_(True)
        qg = qg.detach().requires_grad_(True)
        t = self.time(qs, qg, dense=dense)
        gs, gg = torch.autograd.grad(t.sum(), [qs, qg], create_graph=create_graph)  # [N, d] each
        eps = 1e-12
        ss = 1.0 / torch.sqrt((gs**2).sum(-1) + eps)
        sg = 1.0 / torch.sqrt((gg**2).sum(-1) + eps)
        return (t, ss, sg, gs, gg) if with_grads else (t, ss, sg)

    def __getstate__(self) -> dict:
        """Copies and pickles leave the compiled twin behind (numba objects do not pickle); it is rebuilt on use."""
        state = dict(super().__getstate__())
        state["_fast_cache"] = None
        state.pop("_plist", None)
        return state

    # --- inference (compiled) --------------------------------------------------------------------------
    @property
    def fast(self):
        """The compiled twin (:class:`~fbnt_ompl.field.kernels.fbnt.FastField`) of the current weights, rebuilt when they
        change (during training)."""
        from fbnt_ompl.field.kernels.fbnt import FastField

        if not hasattr(self, "_plist"):
            self._plist = [p for _, enc in self.levels() for p in (*enc.weights, *enc.biases)]
        key = tuple((p.data_ptr(), p._version) for p in self._plist)
        if self._fast_cache is None or self._fast_cache[0] != key:
            self._fast_cache = (key, FastField(self))
        return self._fast_cache[1]

    def twin(self):
        """A new compiled twin of the current weights (:class:`~fbnt_ompl.field.kernels.fbnt.FastField`), not cached."""
        from fbnt_ompl.field.kernels.fbnt import FastField

        return FastField(self)
