"""The physics loss of training: the Eikonal residual of eq. 8 between the field's speed and the target S*.

The field's speed at both ends of a pair, ``S = 1 / |grad T|``, is compared with the (progressively blended)
target speed S* of the TSDF model; the terms and their switches are in :class:`~fbnt_ompl.field.config.TrainConfig`
(``loss``, ``paper_weight``, ``lower_bound_weight``, ``upper_bound_weight``, ``seam_weight``, ``wall_normal_weight``,
``time_weight``, ``progressive_*``).
"""

from __future__ import annotations

import torch

from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.field.speed import max_speed
from fbnt_ompl.field.representation import Field
from fbnt_ompl.train.sampler import PairBatch


def speed_blend(cfg: FieldConfig, progress: float) -> float:
    """Weight a of the progressive speed ``a S* + (1 - a) S*_max`` at ``progress`` in [0, 1] of training."""
    tc = cfg.train
    if tc.progressive_start >= 1:
        return 1.0
    return tc.progressive_start + (1 - tc.progressive_start) * min(1.0, progress / tc.progressive_fraction)


def pair_loss(model: Field, b: PairBatch, cfg: FieldConfig, dense: bool = False, progress: float = 1.0
              ) -> torch.Tensor:
    """Mean loss over a batch (differentiable in the weights); ``dense`` evaluates every subdomain.

    ``progress`` in [0, 1] is the fraction of training done (for the progressive speed).
    """
    wall = cfg.train.wall_normal_weight > 0 and b.ns is not None
    out = model.time_and_speed(b.qs, b.qg, create_graph=True, dense=dense, with_grads=wall)
    t, ss, sg = out[:3]
    a = speed_blend(cfg, progress)
    top = max_speed(cfg.speed)
    ts, tg = a * b.ss + (1 - a) * top, a * b.sg + (1 - a) * top  # [N] blended targets S*
    rs, rg = ss / ts, sg / tg  # S / S*
    paper = (torch.sqrt(rs) - 1) ** 2 + (torch.sqrt(rg) - 1) ** 2  # [N], eq. 8
    inverse = (torch.rsqrt(rs) - 1) ** 2 + (torch.rsqrt(rg) - 1) ** 2  # [N]
    if cfg.train.loss == "log":  # (log sqrt(S/S*))^2: eq. 8 near S = S*, unbounded when too fast or too slow
        loss = 0.25 * (torch.log(rs) ** 2 + torch.log(rg) ** 2)
    else:
        loss = {"paper": paper, "inverse": inverse, "symmetric": paper + inverse,
                "mixed": inverse + cfg.train.paper_weight * paper}[cfg.train.loss]
    if cfg.train.lower_bound_weight > 0:
        lb = torch.linalg.vector_norm(b.qs - b.qg, dim=-1) / max_speed(cfg.speed)  # [N] straight line at top speed
        loss = loss + cfg.train.lower_bound_weight * (torch.relu(lb - t) / (lb + 0.1)) ** 2
    if cfg.train.upper_bound_weight > 0 and b.sight is not None:
        seen = torch.isfinite(b.sight)  # [N] pairs joined by a sight line
        c = torch.where(seen, b.sight, torch.zeros_like(b.sight))
        ub = torch.where(seen, (torch.relu(t - c) / (c + 0.1)) ** 2, torch.zeros_like(t))
        loss = loss + cfg.train.upper_bound_weight * ub
    if cfg.train.seam_weight > 0 and hasattr(model, "seam_spread"):
        m = cfg.model
        spread = model.seam_spread(torch.cat([b.qs, b.qg], 0))  # [2N]
        loss = loss + cfg.train.seam_weight * (m.alpha * m.beta) ** 2 * (spread[:len(b)] + spread[len(b):])
    if wall:  # (1.001 - S*) |S* grad T + n|^2 at both ends: -grad T turned away from the wall in the slow band
        gs, gg = out[3], out[4]  # [N, d]
        if cfg.train.wall_normal_inward:  # only the part of -grad T that heads into the wall
            es = torch.relu(ts * (gs * b.ns).sum(-1)) ** 2
            eg = torch.relu(tg * (gg * b.ng).sum(-1)) ** 2
        else:
            es = ((ts[:, None] * gs + b.ns) ** 2).sum(-1)
            eg = ((tg[:, None] * gg + b.ng) ** 2).sum(-1)
        ws, wg = (1.001 - ts).clamp_min(0) * es, (1.001 - tg).clamp_min(0) * eg
        loss = loss + cfg.train.wall_normal_weight * (ws + wg)
    if cfg.train.time_weight > 0:
        wt = torch.exp(-cfg.train.time_weight * t.detach())
        return (wt * loss).sum() / wt.sum()
    return loss.mean()
