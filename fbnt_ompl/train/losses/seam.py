"""Seam agreement (experimental, FB-NTFields only): the subdomains blended at a point are pulled to one embedding.

``(alpha beta)^2 sum_i w_i |Phi_i - Phi|^2`` at both ends of each pair bounds the window-gradient part of
``grad Phi``, which turns ``grad T`` without changing its length.
"""

from __future__ import annotations

import torch

from fbnt_ompl.train.losses.term import Evaluation, Term


class Seam(Term):
    """The weighted spread of the blended embeddings at both ends of each pair."""

    key = "seam"

    @property
    def weight(self) -> float:
        m = self.cfg.model
        return float(self.settings.weight) * (m.alpha * m.beta) ** 2 if self.settings.weight > 0 else 0.0

    def applies(self, model, ev, b, bounds) -> bool:
        return hasattr(model, "seam_spread")

    def loss(self, model, ev: Evaluation, b, bounds) -> torch.Tensor:
        spread = model.seam_spread(torch.cat([b.qs, b.qg], 0))  # [2N]
        return spread[:len(b)] + spread[len(b):]
