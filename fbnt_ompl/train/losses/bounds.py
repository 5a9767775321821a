"""Bounds on T that need no solver: the Euclidean lower bound, the sight-line and the path upper bounds.

Each is a relative hinge ``(relu(x) / (c + 0.1))^2`` on pairs whose optimal time is known to lie on one side of a
value ``c``: no path is faster than the straight line at the top speed (lower bound), and any path the robot can
travel is at least as slow as the optimum (upper bounds: the straight segment where it is clear, quasimetric RL's
local constraint; refined descents of the mining rounds, H-NTFields' roadmap bounds).
"""

from __future__ import annotations

import torch

from fbnt_ompl.field.speed import max_speed
from fbnt_ompl.train.losses.term import Evaluation, Term


class LowerBound(Term):
    """``(relu(L - T) / (L + 0.1))^2`` with ``L = |qs - qg| / S*_max`` per pair."""

    key = "lower_bound"

    def loss(self, model, ev: Evaluation, b, bounds) -> torch.Tensor:
        lb = torch.linalg.vector_norm(b.qs - b.qg, dim=-1) / max_speed(self.cfg.speed)  # [N] straight line at top speed
        return (torch.relu(lb - ev.t) / (lb + 0.1)) ** 2


class UpperBound(Term):
    """``(relu(T - c) / (c + 0.1))^2`` per pair joined by a clear straight segment of travel time ``c``."""

    key = "upper_bound"
    needs = frozenset({"sight"})

    def applies(self, model, ev, b, bounds) -> bool:
        return b.sight is not None

    def loss(self, model, ev: Evaluation, b, bounds) -> torch.Tensor:
        seen = torch.isfinite(b.sight)  # [N] pairs joined by a sight line
        c = torch.where(seen, b.sight, torch.zeros_like(b.sight))
        return torch.where(seen, (torch.relu(ev.t - c) / (c + 0.1)) ** 2, torch.zeros_like(ev.t))


class PathBound(Term):
    """Mean of ``(relu(T(a, b) - c) / (c + 0.1))^2`` (plus the lower side ``relu(lambda c - T)`` when set) over the
    step's path-bound pairs ``a, b [n, d]`` with path times ``c [n]``."""

    key = "path_bound"
    needs = frozenset({"path_bounds"})
    per_pair = False

    def applies(self, model, ev, b, bounds) -> bool:
        return bounds is not None and len(bounds[2]) > 0

    def loss(self, model, ev: Evaluation, b, bounds) -> torch.Tensor:
        qa, qb, c = bounds
        t = model.time(qa, qb)  # [n]
        bound = torch.relu(t - c)
        if self.settings.lower > 0:
            bound = bound + torch.relu(self.settings.lower * c - t)
        return ((bound / (c + 0.1)) ** 2).mean()
