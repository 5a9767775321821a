"""Temporal-difference (TD) consistency of T along the descent: an addition to the paper's loss.

The Eikonal loss of eq. 8 holds ``|grad T| = 1/S*`` point by point. A spurious minimum of
``T(., g)`` (where a descent stalls) satisfies it too: the gradient flips across the minimum but its
norm stays right. What it breaks is consistency over a finite step: along a descent the arrival time
must fall by the travel time of each step. This module rolls out ``horizon`` steps of the same
one-sided descent the planner runs (eq. 9 with the clearance guard, steps of ``step`` metres,
the goal fixed), starting at a training pair's start, and targets

    T(q_0, g)  ~  T(q_n, g) + sum_k  integral_{q_k}^{q_{k+1}} ds / S*(q)        (Bellman / TD target)

with no gradient through the right-hand side (after TD-NTFields, Ni and Qureshi, ICLR 2025, whose
target is T(q - h S grad T) + h / S). The step's travel time integrates ``1/S*`` of the training
speed (the progressive blend while it ramps) at ``cost_points`` points per step, so a step that
runs into the slow band along a wall pays for it. At a spurious minimum the rollout oscillates and
the target cannot be met without removing the minimum; in free space the target is the Eikonal
condition over the step. Half of the TD pairs roll out from the goal end (T is symmetric).

The map enters only through its signed distance grid (the speed model and the guard), as in eq. 8:
no travel-time labels. Settings: :class:`~fbnt_ompl.field.train_config.TDConfig` (``train.td``).
"""

from __future__ import annotations

import numpy as np
import torch

from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.field.fbnt import TimeField
from fbnt_ompl.field.speed import max_speed, target_speed
from fbnt_ompl.core.world import GridWorld
from fbnt_ompl.train.losses.term import Evaluation, Term


class GridSampler:
    """Multilinear interpolation of a world's signed distance grid (and its gradient) in torch.

    Points outside the map get the nearest border value minus how far outside they are, as
    :meth:`GridWorld.distance` does.
    """

    def __init__(self, world: GridWorld, device: torch.device | str = "cpu", dtype=torch.float32):
        sd = np.array(world.signed_distance_grid, float)  # a writable copy
        self.values = torch.as_tensor(sd, dtype=dtype, device=device)  # [*shape]
        self.grads = torch.as_tensor(np.stack(np.gradient(sd, world.resolution), -1) if min(sd.shape) > 1
                                     else np.zeros(sd.shape + (sd.ndim,)), dtype=dtype, device=device)  # [*shape, d]
        self.origin = torch.tensor(np.array(world.origin, float), dtype=dtype, device=device)  # [d]
        self.lo = torch.tensor(np.array(world.lo, float), dtype=dtype, device=device)
        self.hi = torch.tensor(np.array(world.hi, float), dtype=dtype, device=device)
        self.res = float(world.resolution)
        self.shape = torch.as_tensor(sd.shape, device=device)  # [d]
        self.dim = sd.ndim
        self.corners = torch.tensor([[(c >> a) & 1 for a in range(self.dim)] for c in range(1 << self.dim)],
                                    device=device)  # [2^d, d] the cell's corners as offsets
        self.strides = torch.as_tensor(np.array([int(np.prod(sd.shape[a + 1:])) for a in range(self.dim)]),
                                       device=device)  # [d] of the flattened grid
        self.flat_values = self.values.reshape(-1)  # [cells]
        self.flat_grads = self.grads.reshape(-1, self.dim)  # [cells, d]

    def _corners(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The flat indices ``[N, 2^d]`` of the grid points around ``q [N, d]`` and their multilinear weights
        ``[N, 2^d]``, every corner in one gather."""
        u = (q - self.origin) / self.res - 0.5  # [N, d] in cell-centre units
        top = (self.shape - 1).to(q.dtype)
        u = torch.minimum(torch.clamp(u, min=0.0), top)
        i0 = torch.minimum(torch.floor(u), torch.clamp(top - 1, min=0)).long()  # [N, d]
        t = (u - i0.to(q.dtype)).clamp(0, 1)  # [N, d]
        idx = torch.minimum(i0[:, None, :] + self.corners, self.shape - 1)  # [N, 2^d, d]
        w = torch.where(self.corners.bool(), t[:, None, :], 1 - t[:, None, :]).prod(-1)  # [N, 2^d]
        return (idx * self.strides).sum(-1), w

    def _distance(self, q: torch.Tensor, idx: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        """The signed distance ``[N]`` at ``q [N, d]`` from its corners (:meth:`_corners`), less how far outside the
        map a point is."""
        outside = torch.clamp(self.lo - q, min=0) + torch.clamp(q - self.hi, min=0)
        return (w * self.flat_values[idx]).sum(-1) - torch.linalg.vector_norm(outside, dim=-1)

    def distance(self, q: torch.Tensor) -> torch.Tensor:
        """Signed distance in metres at points ``q [N, d]`` -> ``[N]``."""
        return self._distance(q, *self._corners(q))

    def gradient(self, q: torch.Tensor) -> torch.Tensor:
        """Gradient of the signed distance at ``q [N, d]`` -> ``[N, d]`` (interpolated central differences)."""
        idx, w = self._corners(q)
        return (w[..., None] * self.flat_grads[idx]).sum(1)

    def distance_and_gradient(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """:meth:`distance` ``[N]`` and :meth:`gradient` ``[N, d]`` at ``q [N, d]`` from one lookup of the corners."""
        idx, w = self._corners(q)
        return self._distance(q, idx, w), (w[..., None] * self.flat_grads[idx]).sum(1)


class TDRollout:
    """TD targets of one world and config (see the module docstring)."""

    def __init__(self, world: GridWorld, cfg: FieldConfig, device: torch.device | str = "cpu"):
        self.cfg = cfg
        self.grid = GridSampler(world, device)
        self.r = cfg.robot_radius
        self.top = max_speed(cfg.speed)

    def speed(self, q: torch.Tensor, blend: float) -> torch.Tensor:
        """Training speed ``a S* + (1 - a) S*_max`` at ``q [N, d]`` -> ``[N]`` (``blend`` = a)."""
        s = target_speed(self.grid.distance(q), self.r, self.cfg.speed)
        return blend * s + (1 - blend) * self.top

    def guard(self, q: torch.Tensor, margin: float) -> torch.Tensor:
        """Points pushed up the clearance gradient to a robot clearance of at least ``margin`` metres."""
        todo = torch.arange(len(q), device=q.device)  # [n] the points still checked (a point left alone stays)
        for _ in range(3):
            dist, g = self.grid.distance_and_gradient(q[todo])  # [n], [n, d]
            clear = dist - self.r
            low = clear < margin
            if not bool(low.any()):
                break
            todo, clear, g = todo[low], clear[low], g[low]
            gn = torch.linalg.vector_norm(g, dim=-1, keepdim=True).clamp(min=1e-9)
            q = q.index_copy(0, todo, q[todo] + (margin - clear)[:, None] * g / gn)
        return q

    def step_cost(self, a: torch.Tensor, b: torch.Tensor, blend: float, points: int) -> torch.Tensor:
        """Travel time ``integral ds / S`` along segments ``a -> b [N, d]`` (midpoint rule) -> ``[N]``."""
        f = (torch.arange(points, device=a.device, dtype=a.dtype) + 0.5) / points  # [m]
        pts = a[:, None] + f[None, :, None] * (b - a)[:, None]  # [N, m, d]
        inv = 1.0 / self.speed(pts.reshape(-1, a.shape[1]), blend).reshape(len(a), points)  # [N, m]
        return torch.linalg.vector_norm(b - a, dim=-1) * inv.mean(1)

    def targets(self, model: TimeField, q0: torch.Tensor, goal: torch.Tensor, blend: float,
                g0: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Rollouts from ``q0`` towards fixed ``goal`` (``[N, d]``); returns the TD targets ``[N]`` and a mask ``[N]``
        that keeps pairs whose rollout took at least one step (ends farther apart than a step). ``g0`` is
        ``dT/dq [N, d]`` at ``q0`` when the caller has it (the step's evaluation of the batch): the first step then
        needs no evaluation of the field."""
        td = self.cfg.train.td
        h = td.step
        goal = goal.detach()
        with torch.no_grad():
            pg = model.embed(goal)  # [N, k] the goal's embedding, fixed for the rollout
        q = q0.detach().clone()  # [N, d]
        steps = []  # (from [N, d], to [N, d], live [N]) of each step; their travel times in one lookup below
        for k in range(td.horizon):
            live = torch.linalg.vector_norm(q - goal, dim=-1) > h  # [N]
            if not bool(live.any()):
                break
            if k == 0 and g0 is not None:
                g = g0.detach()  # [N, d]
            else:
                qv = q.clone().requires_grad_(True)
                t = model.time_from_embeddings(model.embed(qv), pg)
                (g,) = torch.autograd.grad(t.sum(), [qv])  # [N, d]
            u = -g / torch.linalg.vector_norm(g, dim=-1, keepdim=True).clamp(min=1e-9)
            nxt = self.guard(q + h * u, td.guard)
            nxt = torch.where(live[:, None], nxt, q)
            steps.append((q, nxt, live))
            q = nxt
        with torch.no_grad():
            target = model.time_from_embeddings(model.embed(q), pg)  # [N]
            if steps:
                a, b, live = (torch.stack(v) for v in zip(*steps))  # [n_steps, N, d], ..., [n_steps, N]
                cost = self.step_cost(a.reshape(-1, a.shape[-1]), b.reshape(-1, b.shape[-1]), blend,
                                      td.cost_points).reshape(live.shape)  # [n_steps, N]
                target = target + torch.where(live, cost, torch.zeros_like(cost)).sum(0)
                moved = live.any(0)
            else:
                moved = torch.zeros(len(q), dtype=torch.bool, device=q.device)
        return target, moved


def td_loss(model: TimeField, rollout: TDRollout, qs: torch.Tensor, qg: torch.Tensor, blend: float,
            t: torch.Tensor | None = None, gs: torch.Tensor | None = None, gg: torch.Tensor | None = None
            ) -> torch.Tensor:
    """Mean relative TD error ``((T(q0, g) - target) / (target + 0.1))^2`` over pairs ``[N, d]``; half roll out from
    the goal. ``t = T(qs, qg) [N]`` (differentiable in the weights) and ``gs, gg = dT/dqs, dT/dqg [N, d]`` when the
    caller evaluated the pairs already (T is symmetric, so ``t`` serves both halves); otherwise evaluated here."""
    half = len(qs) // 2
    q0 = torch.cat([qs[:half], qg[half:]])  # [N, d] rollout starts
    goal = torch.cat([qg[:half], qs[half:]])
    g0 = torch.cat([gs[:half], gg[half:]]) if gs is not None and gg is not None else None  # [N, d] at q0
    target, keep = rollout.targets(model, q0, goal, blend, g0)
    if t is None:
        t = model.time(q0, goal)  # [N], differentiable in the weights
    err = ((t - target) / (target + 0.1)) ** 2
    return (err * keep).sum() / keep.sum().clamp(min=1)


class TemporalDifference(Term):
    """:func:`td_loss` on the first ``pairs`` pairs of each batch, once ``start`` of training is reached."""

    key = "td"
    per_pair = False

    def __init__(self, cfg: FieldConfig, world: GridWorld | None = None, device: torch.device | str = "cpu",
                 share=None):
        super().__init__(cfg, world, device, share)
        self.rollout = TDRollout(world, cfg, device) if self.enabled() and world is not None else None
        self.pairs = (share or (lambda n: n))(self.settings.pairs)
        """Rollout pairs per step (this worker's share in a data-parallel training)."""

    def applies(self, model, ev: Evaluation, b, bounds) -> bool:
        return ev.progress >= self.settings.start

    def loss(self, model, ev: Evaluation, b, bounds) -> torch.Tensor:
        m = min(self.pairs, len(b))
        cut = lambda x: None if x is None else x[:m]  # noqa: E731
        return td_loss(model, self.rollout, b.qs[:m], b.qg[:m], ev.blend, cut(ev.t), cut(ev.gs), cut(ev.gg))
