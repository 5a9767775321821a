"""Single-network time fields: the NTFields and P-NTFields baselines (one network over the whole map).

NTFields (Ni and Qureshi, ICLR 2023) and P-NTFields (Ni and Qureshi, 2023) predict a factor
``tau(qs, qg)`` in (0, 1) and ``T = |qs - qg| / tau``. One encoder ``f`` (shared by both ends) maps a
map-normalised point (``(q - centre) / L``, inside [-0.5, 0.5]^d) to features; a symmetric operator
joins ``f(qs)`` and ``f(qg)`` into their elementwise maximum and minimum (exact for NTFields, a
log-sum-exp with sharpness 10 for P-NTFields), so ``T(qs, qg) = T(qg, qs)``; a generator turns that into
``tau = sigmoid(0.1 y)``. P-NTFields adds random Fourier features of the input, Softplus activations
and the viscosity term: the loss matches ``1 / (1/S + gamma Laplacian(tau))`` (the speed of the
semi-linear, viscous Eikonal equation) instead of ``S`` to the target speed. Layer structure, sizes and the
symmetric operator follow their public code (ruiqini/NTFields, ruiqini/P-NTFields), re-written here.

:class:`SingleNetField` has the interface the trainer, the descent, the subgoal graph and the planner use
(:class:`~fbnt_ompl.field.fbnt.TimeField`'s): ``dec`` (the same decomposition, used by the pair sampler
and the subgoal graph, not by the network), ``time``, ``time_and_speed``, ``embed`` /
``time_from_embeddings`` (the "embedding" of a point is the point and its features) and ``fast``, the
compiled twin (:class:`~fbnt_ompl.field.kernels.single.SingleFastField`) whose descent takes the same
compiled steps as FB-NTFields' (:func:`~fbnt_ompl.field.kernels.common.step_update`).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from fbnt_ompl.field.config import SHARPNESS, FieldConfig, SingleNetConfig
from fbnt_ompl.field.decomposition import Decomposition
from fbnt_ompl.field.representation import FieldFacts


def parameter_count(cfg: SingleNetConfig, dim: int, width: int) -> int:
    """Trainable parameters of the network of ``cfg`` at encoder width ``width`` for ``dim``-D points."""
    h, h2 = width, 2 * width
    n_in = 2 * cfg.fourier_features if cfg.fourier_features else dim
    lin = lambda a, b: a * b + b  # noqa: E731
    n = lin(n_in, h) + cfg.encoder_blocks * 2 * lin(h, h) + lin(h, h)
    n += (lin(h2, h2) if cfg.generator_input_layer else 0) + cfg.generator_blocks * 2 * lin(h2, h2)
    return n + lin(h2, h) + lin(h, 1)


def width_for(cfg: SingleNetConfig, dim: int) -> int:
    """``cfg.width``, or the width whose parameter count is closest to ``cfg.parameters``."""
    if cfg.width:
        return int(cfg.width)
    return min(range(2, 4097), key=lambda w: abs(parameter_count(cfg, dim, w) - cfg.parameters))


class _Block(nn.Module):
    """Residual block of both papers: ``act(L2(act(L1 x)) + x)``."""

    def __init__(self, width: int, act):
        super().__init__()
        self.l1, self.l2, self.act = nn.Linear(width, width), nn.Linear(width, width), act

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.l2(self.act(self.l1(x))) + x)


class SingleNetwork(nn.Module):
    """Encoder, symmetric operator and generator of NTFields / P-NTFields (see the module docstring)."""

    def __init__(self, dim: int, cfg: SingleNetConfig, seed: int = 0):
        super().__init__()
        self.cfg, self.dim = cfg, dim
        self.width = h = width_for(cfg, dim)
        gen = torch.Generator().manual_seed(seed)
        p = cfg.fourier_features
        # fixed random frequencies (not trained), cycles per normalised map width
        self.register_buffer("freqs", cfg.fourier_scale * torch.randn(dim, max(p, 1), generator=gen))  # [d, p]
        act = nn.ELU() if cfg.activation == "elu" else nn.Softplus(beta=SHARPNESS)
        self.act = act
        self.enc_in = nn.Linear(2 * p if p else dim, h)
        self.enc_blocks = nn.ModuleList([_Block(h, act) for _ in range(cfg.encoder_blocks)])
        self.enc_out = nn.Linear(h, h)
        self.gen_in = nn.Linear(2 * h, 2 * h) if cfg.generator_input_layer else None
        self.gen_blocks = nn.ModuleList([_Block(2 * h, act) for _ in range(cfg.generator_blocks)])
        self.gen_mid = nn.Linear(2 * h, h)
        self.gen_out = nn.Linear(h, 1)
        for m in self.modules():  # both papers' initialisation: U(-2/sqrt(fan_in), 2/sqrt(fan_in))
            if isinstance(m, nn.Linear):
                bound = 2.0 / math.sqrt(m.weight.shape[1])
                with torch.no_grad():
                    m.weight.uniform_(-bound, bound, generator=gen)
                    m.bias.uniform_(-bound, bound, generator=gen)

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Features ``[N, h]`` of normalised points ``x [N, d]``."""
        if self.cfg.fourier_features:
            z = 2 * math.pi * x @ self.freqs  # [N, p]
            x = torch.cat([torch.sin(z), torch.cos(z)], dim=-1)  # [N, 2p]
        x = self.act(self.enc_in(x))
        for b in self.enc_blocks:
            x = b(x)
        return self.enc_out(x)

    def tau(self, fs: torch.Tensor, fg: torch.Tensor) -> torch.Tensor:
        """``tau [N]`` in (0, 1) from the features of both ends ``[N, h]`` (symmetric in them)."""
        if self.cfg.symmetric == "max":
            x = torch.cat([torch.maximum(fs, fg), torch.minimum(fs, fg)], dim=-1)  # [N, 2h]
        else:
            both = torch.stack([fs, fg], dim=0)  # [2, N, h]
            x = torch.cat([torch.logsumexp(SHARPNESS * both, 0) / SHARPNESS,
                           -torch.logsumexp(-SHARPNESS * both, 0) / SHARPNESS], dim=-1)
        if self.gen_in is not None:
            x = self.act(self.gen_in(x))
        for b in self.gen_blocks:
            x = b(x)
        x = self.act(self.gen_mid(x))
        return torch.sigmoid(0.1 * self.gen_out(x))[:, 0]


class SingleNetField(FieldFacts, nn.Module):
    """Arrival-time field ``T = |qs - qg| / tau(qs, qg)`` of one network over the map (NTFields, P-NTFields)."""

    def __init__(self, decomposition: Decomposition, cfg: FieldConfig):
        super().__init__()
        self.dec, self.cfg = decomposition, cfg
        self.net = SingleNetwork(decomposition.dim, cfg.single, seed=cfg.model.seed)
        lo, hi = np.asarray(decomposition.lo, float), np.asarray(decomposition.hi, float)
        self.register_buffer("centre", torch.tensor(0.5 * (lo + hi), dtype=torch.float32))  # [d]
        self.length = float((hi - lo).max())
        """Normalising length L in metres: the network sees ``(q - centre) / L``."""
        self._fast_cache: tuple | None = None

    def n_params(self) -> int:
        """Trainable parameter count (the fixed frequencies are not counted)."""
        return sum(p.numel() for p in self.net.parameters())

    # --- time ---------------------------------------------------------------------------------------
    def embed(self, q: torch.Tensor) -> torch.Tensor:
        """The point and its encoder features, ``[N, d + h]`` (what :meth:`time_from_embeddings` needs of one end)."""
        return torch.cat([q, self.net.encode((q - self.centre.to(q.dtype)) / self.length)], dim=-1)

    def time_from_embeddings(self, ps: torch.Tensor, pg: torch.Tensor) -> torch.Tensor:
        """``T [N]`` (metres of free-space travel) from :meth:`embed` of both ends ``[N, d + h]``."""
        d = self.dim
        dist = torch.sqrt(((ps[:, :d] - pg[:, :d]) ** 2).sum(-1) + 1e-12)  # [N]
        return dist / self.net.tau(ps[:, d:], pg[:, d:])

    def time(self, qs: torch.Tensor, qg: torch.Tensor, dense: bool = False) -> torch.Tensor:
        """Arrival time ``T(qs, qg)`` for pairs ``[N, d]`` -> ``[N]`` (``dense`` is accepted for the interface)."""
        p = self.embed(torch.cat([qs, qg], 0))  # [2N, d + h]
        return self.time_from_embeddings(p[: len(qs)], p[len(qs):])

    def time_and_speed(self, qs: torch.Tensor, qg: torch.Tensor, create_graph: bool = True, dense: bool = False,
                       with_grads: bool = False) -> tuple[torch.Tensor, ...]:
        """T ``[N]`` and the speeds at both ends ``[N]`` the loss matches to S*, differentiable in the weights;
        ``with_grads`` adds ``dT/dqs, dT/dqg [N, d]`` (per metre).

        ``S = 1 / |grad T|``; with ``single.viscosity`` gamma > 0 and ``create_graph`` (training) the viscous
        speed of P-NTFields ``1 / (1/S + gamma L^2 Laplacian_q tau)`` (the Laplacian in map-normalised
        coordinates, so gamma means what it means in P-NTFields); its inverse is floored at 1e-3 where the Laplacian
        term would make it negative (the viscous speed is then 1000, far from any target: a large loss).
        """
        qs = qs.detach().requires_grad_(True)
        qg = qg.detach().requires_grad_(True)
        p = self.embed(torch.cat([qs, qg], 0))
        ps, pg = p[: len(qs)], p[len(qs):]
        tau = self.net.tau(ps[:, self.dim:], pg[:, self.dim:])  # [N]
        dist = torch.sqrt(((qs - qg) ** 2).sum(-1) + 1e-12)
        t = dist / tau
        gs, gg = torch.autograd.grad(t.sum(), [qs, qg], create_graph=create_graph)  # [N, d] each
        inv_s = torch.sqrt((gs ** 2).sum(-1) + 1e-12)  # 1/S
        inv_g = torch.sqrt((gg ** 2).sum(-1) + 1e-12)
        gamma = self.cfg.single.viscosity
        if gamma > 0 and create_graph:
            lap_s, lap_g = self._laplacians(tau, qs, qg)
            scale = gamma * self.length ** 2
            inv_s = torch.clamp(inv_s + scale * lap_s, min=1e-3)
            inv_g = torch.clamp(inv_g + scale * lap_g, min=1e-3)
        return (t, 1.0 / inv_s, 1.0 / inv_g, gs, gg) if with_grads else (t, 1.0 / inv_s, 1.0 / inv_g)

    def _laplacians(self, tau: torch.Tensor, qs: torch.Tensor, qg: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Laplacians of ``tau`` in the start and in the goal (per square metre), ``[N]`` each, differentiable."""
        dts, dtg = torch.autograd.grad(tau.sum(), [qs, qg], create_graph=True)  # [N, d] each
        lap_s = torch.zeros_like(tau)
        lap_g = torch.zeros_like(tau)
        for a in range(self.dim):
            lap_s = lap_s + torch.autograd.grad(dts[:, a].sum(), qs, create_graph=True)[0][:, a]
            lap_g = lap_g + torch.autograd.grad(dtg[:, a].sum(), qg, create_graph=True)[0][:, a]
        return lap_s, lap_g

    def __getstate__(self) -> dict:
        """Copies and pickles leave the inference twin behind; it is rebuilt on use."""
        state = dict(super().__getstate__())
        state["_fast_cache"] = None
        return state

    # --- inference ----------------------------------------------------------------------------------
    @property
    def fast(self):
        """The compiled twin (:class:`~fbnt_ompl.field.kernels.single.SingleFastField`) of the current weights,
        rebuilt when they change (during training)."""
        key = tuple((p.data_ptr(), p._version) for p in self.net.parameters())
        if self._fast_cache is None or self._fast_cache[0] != key:
            self._fast_cache = (key, self.twin())
        return self._fast_cache[1]

    def twin(self):
        """A new compiled twin of the current weights, not cached."""
        from fbnt_ompl.field.kernels.single import SingleFastField

        return SingleFastField(self)

    def time_and_grad(self, q: np.ndarray, q_other: np.ndarray, chunk: int = 4096) -> tuple[np.ndarray, np.ndarray]:
        """``T(q, q_other) [N]`` and ``dT/dq [N, d]`` (per metre) for points ``[N, d]`` in metres."""
        return self.fast.time_and_grad(q, q_other)

    def both_grads(self, qs: np.ndarray, qg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``T [N]``, ``dT/dqs [N, d]`` and ``dT/dqg [N, d]``."""
        return self.fast.both_grads(qs, qg)
