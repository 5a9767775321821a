"""Why a descent failed: failure kinds per query and a figure of each failed query.

Kinds (of a query the validator or the descent rejects), decided from where the bidirectional
descent's two ends stopped:

* ``collision`` - the ends met but the validator found a collision on the path;
* ``leak`` - the ends stalled close together (within ``LEAK_GAP``) on opposite sides of an obstacle: the
  straight segment between them leaves the robot's free space (the learnt T leaks through it);
* ``wall stall`` - an end stalled pressed against an obstacle (robot clearance below ``WALL_CLEARANCE``)
  with the ends apart: T(., other end) has a spurious minimum at that wall;
* ``seam stall`` - the ends stalled in free sight of each other, with one of them in the overlap of
  two or more subdomains (no subdomain holds 90 % of the window weight there);
* ``open stall`` - the ends stalled in free sight of each other inside one subdomain.
"""

from __future__ import annotations

import numpy as np

from fbnt_ompl.descent.descent import DescentResult
from fbnt_ompl.field.fbnt import TimeField
from fbnt_ompl.core.world import GridWorld

KINDS = ("collision", "leak", "wall stall", "seam stall", "open stall")
"""Failure kinds, in the order they are tested."""

LEAK_GAP = 1.0
"""Largest distance in metres between the stalled ends of a ``leak``."""

WALL_CLEARANCE = 0.1
"""Robot clearance in metres below which a stalled end counts as pressed against an obstacle."""


def segment_blocked(world: GridWorld, robot_radius: float, a: np.ndarray, b: np.ndarray, step: float | None = None
                    ) -> bool:
    """True when the robot does not fit somewhere on the straight segment ``a -> b`` (metres, distance grid)."""
    step = step or 0.5 * world.resolution
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
    pts = a[None] + np.linspace(0, 1, n)[:, None] * (b - a)[None]
    return bool((world.distance(pts) < robot_radius).any())


def dominant_weight(model: TimeField, x: np.ndarray) -> np.ndarray:
    """Largest normalised window weight at points ``x [n, d]`` -> ``[n]`` (1 inside one subdomain's core)."""
    _, w, _ = model.dec.weights_np(np.atleast_2d(x))  # [n, K]
    s = w.sum(1)
    return np.where(s > 0, w.max(1) / np.maximum(s, 1e-12), 1.0)


def failure_kind(model: TimeField, world: GridWorld, converged: bool, valid: bool, end_s: np.ndarray,
                 end_g: np.ndarray) -> str | None:
    """Kind of one query's failure (None when it succeeded); ``end_*`` are where the two ends stopped."""
    if converged and valid:
        return None
    if converged:
        return "collision"
    r = model.cfg.robot_radius
    blocked = segment_blocked(world, r, end_s, end_g)
    if blocked and np.linalg.norm(end_s - end_g) <= LEAK_GAP:
        return "leak"
    if (world.distance(np.stack([end_s, end_g])) - r).min() < WALL_CLEARANCE:
        return "wall stall"
    if dominant_weight(model, np.stack([end_s, end_g])).min() < 0.9:
        return "seam stall"
    return "open stall"


def failure_kinds(model: TimeField, world: GridWorld, res: DescentResult, valid: list[bool]) -> list[str | None]:
    """Kind of every query of a descent run with ``keep_traces`` (None for successes)."""
    if res.traces is None:
        raise ValueError("failure kinds need the descent's traces (extract_paths(keep_traces=True))")
    return [failure_kind(model, world, bool(c), bool(v), t[0][-1], t[1][-1])
            for c, v, t in zip(res.converged, valid, res.traces)]


def count_kinds(kinds: list[str | None]) -> dict[str, int]:
    """``{kind: count}`` over :data:`KINDS` (successes not counted)."""
    return {k: sum(1 for x in kinds if x == k) for k in KINDS}


def plot_failure(world: GridWorld, model: TimeField, start: np.ndarray, goal: np.ndarray, traces: tuple,
                 kind: str, path, title: str = "", margin: float = 2.0) -> None:
    """Figure of one failed query: target speed S* as background, contours of T(., goal), both descent traces,
    where they stopped (crosses) and the nearest obstacle point each end presses against (red dots)."""
    import matplotlib.pyplot as plt

    from fbnt_ompl.field.speed import target_speed
    from fbnt_ompl.core.plot import draw_paths, field_grid, save_figure

    r = model.cfg.robot_radius
    ts, tg = traces
    pts = np.vstack([ts, tg, start[None], goal[None]])
    lo = np.maximum(pts.min(0) - margin, world.lo)
    hi = np.minimum(pts.max(0) + margin, world.hi)
    xs, ys, t, _ = field_grid(world, model, goal, step=max(world.resolution, float((hi - lo).max()) / 250))
    mx = (xs >= lo[0]) & (xs <= hi[0])
    my = (ys >= lo[1]) & (ys <= hi[1])
    xs, ys, t = xs[mx], ys[my], t[np.ix_(mx, my)]
    q = np.stack(np.meshgrid(xs, ys, indexing="ij"), -1).reshape(-1, 2)
    d = world.distance(q)
    speed = target_speed(d, r, model.cfg.speed).reshape(len(xs), len(ys))
    occ = (d < 0).reshape(speed.shape)
    fig, ax = plt.subplots(figsize=(8, 7))
    ext = [xs[0], xs[-1], ys[0], ys[-1]]
    im = ax.imshow(np.ma.masked_where(occ, speed).T, origin="lower", extent=ext, cmap="viridis", vmin=0, vmax=1)
    plt.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="target speed S*")
    ax.imshow(np.ma.masked_where(~occ, occ).T, origin="lower", extent=ext, cmap="gray_r", vmin=0, vmax=1.2)
    open_t = t[speed > 0.5]  # contour levels spread over the open space, not the steep wall bands
    levels = np.unique(np.quantile(open_t, np.linspace(0.02, 0.98, 25))) if open_t.size > 25 else 25
    ax.contour(xs, ys, np.ma.masked_where(occ, t).T, levels=levels, colors="white", linewidths=0.6)
    draw_paths(ax, [ts, tg], ["start's descent", "goal's descent"], start[None], goal[None])
    ends = np.stack([ts[-1], tg[-1]])
    ax.plot(ends[:, 0], ends[:, 1], "x", color="red", ms=10, mew=2.5, ls="none")
    grid = world.planning_grid(r)
    from fbnt_ompl.train.losses.td import GridSampler  # the distance gradient the guard uses

    gs = GridSampler(grid)
    import torch

    e = torch.as_tensor(ends, dtype=torch.float32)
    g = gs.gradient(e).numpy()
    dist = gs.distance(e).numpy()
    touch = ends - dist[:, None] * g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-9)
    ax.plot(touch[:, 0], touch[:, 1], "o", color="red", ms=5, ls="none")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or f"{world.name}: {kind}")
    save_figure(fig, path)
