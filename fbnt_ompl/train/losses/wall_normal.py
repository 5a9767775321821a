"""The wall-normal term of TD-NTFields: inside the slow band along walls, the descent is turned away from the wall.

``(1.001 - S*) |S* grad_q T + n|^2`` at both ends of each pair, ``n`` the unit vector away from the nearest obstacle
(the gradient of the signed distance) and ``S*`` the training target speed; in free space (S* = 1) it vanishes.
The one-sided form (``inward``) penalises only ``relu(S* grad_q T . n)^2``, a descent heading into the wall.
"""

from __future__ import annotations

import torch

from fbnt_ompl.train.losses.term import Evaluation, Term


class WallNormal(Term):
    """The wall-normal residual at both ends of each pair."""

    key = "wall_normal"
    needs = frozenset({"grads", "normals"})

    def applies(self, model, ev, b, bounds) -> bool:
        return b.ns is not None and ev.gs is not None

    def loss(self, model, ev: Evaluation, b, bounds) -> torch.Tensor:
        ts, tg, gs, gg = ev.ts, ev.tg, ev.gs, ev.gg  # [N], [N], [N, d], [N, d]
        if self.settings.inward:  # only the part of -grad T that heads into the wall
            es = torch.relu(ts * (gs * b.ns).sum(-1)) ** 2
            eg = torch.relu(tg * (gg * b.ng).sum(-1)) ** 2
        else:
            es = ((ts[:, None] * gs + b.ns) ** 2).sum(-1)
            eg = ((tg[:, None] * gg + b.ng) ** 2).sum(-1)
        return (1.001 - ts).clamp_min(0) * es + (1.001 - tg).clamp_min(0) * eg
