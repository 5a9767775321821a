"""Stacked subdomain encoders: fixed random Fourier features + SIREN, one set of weights per subdomain.

All subdomains' weights live in stacked tensors (``W_l [n_sub, in, out]``), so every subdomain is
evaluated with one batched matmul per layer, never a Python loop over subdomains (paper Sec. III-B:
``Phi_i(q) = f_i(gamma(Norm_i(q)))`` with ``gamma(q) = [cos(2 pi c^T q), sin(2 pi c^T q)]``).

Two evaluation layouts:

* :meth:`SubdomainEncoders.forward_grouped` - only the (point, subdomain) pairs that matter: pairs
  are sorted by subdomain and packed into a padded ``[n_sub, M, d]`` block (``M`` = most pairs in
  one subdomain), evaluated with ``bmm``, and unpacked. Cost ~ number of active pairs. Where one block would
  pad to more than :data:`SPLIT_PADDING` times the active pairs (many subdomains with uneven counts), the
  subdomains are split into blocks of similar counts (within a factor 2, at most :data:`MAX_BLOCKS`), each
  padded to its own largest count and evaluated with its subdomains' weights gathered.
* :meth:`SubdomainEncoders.forward_dense` - every point through every subdomain ``[n_sub, N, d]``;
  the reference the throughput benchmark compares against.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

from fbnt_ompl.field.config import ModelConfig
from fbnt_ompl.field.inference import encoder_params


SPLIT_PADDING = 1.5
"""Padded rows per active pair above which :meth:`SubdomainEncoders.forward_grouped` splits the subdomains into
blocks (below it a block's fixed cost of gathers and calls outweighs the padded rows it saves; measured in
benchmarks/README.md, training speed)."""

MAX_BLOCKS = 4
"""Most blocks of :meth:`SubdomainEncoders.forward_grouped`: counts within a factor 2 of the largest, 4, 8, and the
rest."""


class SubdomainEncoders(nn.Module):
    """``n_sub`` SIRENs over Fourier features of box-normalised coordinates, weights stacked on dim 0."""

    def __init__(self, n_sub: int, dim: int, cfg: ModelConfig, level: int = 0):
        super().__init__()
        self.n_sub, self.dim, self.cfg = n_sub, dim, cfg
        # level 0 (the subdomains) is seeded with cfg.seed; a coarse level (1) with a stream of its own
        gen = torch.Generator().manual_seed(cfg.seed if level == 0 else
                                            int(np.random.SeedSequence([cfg.seed, level]).generate_state(1)[0]))
        p = cfg.fourier_features
        # fixed random frequencies c (not trained), cycles per normalised box width
        self.register_buffer("freqs", cfg.fourier_scale * torch.randn(n_sub, dim, p, generator=gen))  # [n_sub, d, p]
        widths = [2 * p, *cfg.hidden, cfg.embedding]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for li, (a, b) in enumerate(zip(widths[:-1], widths[1:])):
            last = li == len(widths) - 2
            bound = math.sqrt(6.0 / a) / (1.0 if last else cfg.omega)  # SIREN init (Sitzmann et al.)
            if last:
                bound *= 0.1  # small initial embedding differences: initial |grad T| near the free speed
            w = (torch.rand(n_sub, a, b, generator=gen) * 2 - 1) * bound  # [n_sub, in, out]
            bb = (torch.rand(n_sub, 1, b, generator=gen) * 2 - 1) / math.sqrt(a) if not last else torch.zeros(n_sub, 1, b)
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter(bb))  # [n_sub, 1, out]

    def n_params(self) -> int:
        """Trainable parameters (the fixed frequencies are not counted)."""
        return sum(p.numel() for p in self.parameters())

    def _mlp(self, xhat: torch.Tensor, subs: torch.Tensor | None = None) -> torch.Tensor:
        """Stacked evaluation: ``xhat [n_sub, M, d]`` normalised coordinates -> ``[n_sub, M, k]``; with ``subs [s]``
        the subdomains ``subs`` only (``xhat [s, M, d]``, their weights gathered)."""
        pick = (lambda t: t) if subs is None else (lambda t: t.index_select(0, subs))  # noqa: E731
        z = 2 * math.pi * torch.bmm(xhat, pick(self.freqs))  # [n_sub, M, p]
        h = torch.cat([torch.cos(z), torch.sin(z)], dim=-1)  # [n_sub, M, 2p]
        n = len(self.weights)
        for li, (w, b) in enumerate(zip(self.weights, self.biases)):
            a = torch.baddbmm(pick(b), h, pick(w))  # [n_sub, M, out]
            h = torch.sin(self.cfg.omega * a) if li < n - 1 else a
        return h

    def forward_dense(self, xhat: torch.Tensor) -> torch.Tensor:
        """Every subdomain at every point: ``xhat [n_sub, N, d]`` -> ``[n_sub, N, k]``."""
        return self._mlp(xhat)

    def forward_grouped(self, xhat: torch.Tensor, sub: torch.Tensor) -> torch.Tensor:
        """Active pairs only: ``xhat [P, d]`` normalised in subdomain ``sub [P]`` -> embeddings ``[P, k]``."""
        with torch.no_grad():
            order = torch.argsort(sub, stable=True)  # [P]
            s_sorted = sub[order]
            counts = torch.bincount(sub, minlength=self.n_sub)  # [n_sub]
            starts = torch.cumsum(counts, 0) - counts
            rank = torch.arange(len(sub), device=sub.device) - starts[s_sorted]  # [P] slot inside its subdomain
            m = int(counts.max()) if len(sub) else 0
            blocks = self._blocks(counts, m, len(sub))
        if blocks is None:
            packed = xhat.new_zeros(self.n_sub, max(m, 1), self.dim).index_put((s_sorted, rank), xhat[order])
            out = self._mlp(packed)[s_sorted, rank]  # [P, k] in sorted order
            return torch.empty_like(out).index_put((order,), out)  # back to input order
        xs = xhat[order]  # [P, d] sorted by subdomain
        picked, parts = [], []
        for subs, slot, rows, mb in blocks:  # [s] subdomains; per pair [P_b] its subdomain's slot, its sorted position
            packed = xhat.new_zeros(len(subs), mb, self.dim).index_put((slot, rank[rows]), xs[rows])
            parts.append(self._mlp(packed, subs)[slot, rank[rows]])  # [P_b, k]
            picked.append(order[rows])
        out = torch.cat(parts)  # [P, k] in block order
        return torch.empty_like(out).index_put((torch.cat(picked),), out)  # back to input order

    def _blocks(self, counts: torch.Tensor, m: int, pairs: int) -> list | None:
        """The blocks of :meth:`forward_grouped` for pairs per subdomain ``counts [n_sub]`` (largest ``m``): None
        (one block) unless one block pads to more than :data:`SPLIT_PADDING` times the ``pairs``; else per block its
        subdomains ``[s]``, each of its pairs' slot in them ``[P_b]``, its pairs' positions in the sorted order
        ``[P_b]`` and its largest count."""
        if pairs == 0 or self.n_sub * m <= SPLIT_PADDING * pairs:
            return None
        cls = torch.floor(torch.log2(m / counts.clamp(min=1).double())).clamp(0, MAX_BLOCKS - 1).long()  # [n_sub]
        cls = torch.where(counts > 0, cls, torch.full_like(cls, -1))
        sorted_cls = torch.repeat_interleave(cls, counts)  # [P] the class of each pair in sorted order
        slot_of = torch.zeros_like(counts)  # [n_sub] a subdomain's slot in its block
        out = []
        for c in range(MAX_BLOCKS):
            subs = torch.nonzero(cls == c)[:, 0]  # [s]
            if len(subs) == 0:
                continue
            slot_of[subs] = torch.arange(len(subs), device=counts.device)
            rows = torch.nonzero(sorted_cls == c)[:, 0]  # [P_b]
            sub_of_row = torch.repeat_interleave(subs, counts[subs])  # [P_b] (sorted order: subdomains ascending)
            out.append((subs, slot_of[sub_of_row], rows, int(counts[subs].max())))
        return out

    def numpy_params(self) -> dict:
        """float64 numpy copies of the frequencies, weights and biases for the fast inference path."""
        return encoder_params({k: v.detach().cpu().numpy() for k, v in self.state_dict().items()}, self.cfg.omega)
