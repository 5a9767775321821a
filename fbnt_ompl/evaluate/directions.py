"""Where the field's descent direction is wrong: ``-grad_q T(q, g)`` against the time-optimal direction.

For seeded goals, FMM's arrival time under the TSDF speed S* (:func:`~fbnt_ompl.core.geodesic.arrival_times`)
gives the optimal travel time to every point and its descent direction (the gradient of the arrival time,
:func:`~fbnt_ompl.core.geodesic.descent_gradient`). At seeded free points of the goal's component the cosine between
that direction and the field's ``-grad_q T(q, g)`` says whether eq. 9 heads the right way (1), sideways (0) or away
from the goal (-1). The points are binned by their optimal travel time (seconds; metres at the free speed of 1)
and split by where they lie: in one subdomain's core or in an overlap (a seam: no subdomain holds 90 % of the
window weight, as :func:`~fbnt_ompl.evaluate.diagnose.dominant_weight`), in free space or in the slow band along
walls (S* below the free speed). FMM is the reference here, as in every other report; the field never sees it.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from fbnt_ompl.core.geodesic import arrival_times, descent_gradient, read_times
from fbnt_ompl.core.queries import sample_free_points
from fbnt_ompl.core.world import GridWorld
from fbnt_ompl.evaluate.diagnose import dominant_weight
from fbnt_ompl.evaluate.report import RANGE_BINS, bin_label
from fbnt_ompl.field.speed import free_speed, target_speed

WRONG_COS = 0.5
"""A direction more than 60 degrees off the optimal one counts as wrong."""


def _share(cos: np.ndarray, mask: np.ndarray) -> dict:
    """``{'points', 'wrong'}``: how many points ``mask`` selects and the fraction of them with a wrong direction."""
    n = int(mask.sum())
    return {"points": n, "wrong": float((cos[mask] < WRONG_COS).mean()) if n else None}


def direction_agreement(model, world: GridWorld, goals: int = 12, points: int = 300, seed: int = 0) -> dict:
    """Cosines between ``-grad T`` and the optimal direction at ``points`` seeded free points for each of ``goals``
    seeded goals, by optimal travel time (:data:`~fbnt_ompl.evaluate.report.RANGE_BINS`, seconds).

    Returns ``{'goals', 'points', 'bins': [...]}``; each bin holds ``points``, ``cos_median``, ``wrong`` (fraction
    with cosine below :data:`WRONG_COS`), ``reversed`` (below 0), the wrong fraction ``interior`` / ``seam`` (by
    window weight) and ``free`` / ``slow`` (by S*), and ``time_ratio`` (median of T / the optimal time)."""
    r = model.cfg.robot_radius
    speed_cfg = model.cfg.speed
    rng = np.random.default_rng(seed)
    gs, glab = sample_free_points(world, r, goals, rng)
    top = free_speed(speed_cfg)
    rows = []
    for g, lab in zip(gs, glab):
        grid, times = arrival_times(world, r, g, lambda sd: target_speed(sd, r, speed_cfg))
        grad = descent_gradient(grid, times)  # [d, *shape]
        pts, plab = sample_free_points(world, r, points, rng)
        pts = pts[plab == lab]
        opt = read_times(grid, times, pts)  # [n]
        keep = np.isfinite(opt) & (opt > 2 * grid.resolution)
        pts, opt = pts[keep], opt[keep]
        if len(pts) == 0:
            continue
        u = ((pts - grid.origin) / grid.resolution - 0.5).T  # [d, n] cell-centre units
        fmm = np.stack([ndimage.map_coordinates(grad[a], u, order=1, mode="nearest") for a in range(world.dim)], 1)
        t, tg = model.time_and_grad(pts, np.repeat(g[None], len(pts), 0))  # [n], [n, d]
        cos = (tg * fmm).sum(1) / np.maximum(np.linalg.norm(tg, axis=1) * np.linalg.norm(fmm, axis=1), 1e-12)
        seam = dominant_weight(model, pts) < 0.9 if model.method == "fbnt" else np.zeros(len(pts), bool)
        slow = target_speed(world.distance(pts), r, speed_cfg) < 0.99 * top
        rows.append(np.c_[opt, cos, seam, slow, t / opt])
    a = np.concatenate(rows) if rows else np.empty((0, 5))
    bins = []
    for lo, hi in zip(RANGE_BINS[:-1], RANGE_BINS[1:]):
        b = a[(a[:, 0] >= lo) & (a[:, 0] < hi)]
        cos, seam, slow = b[:, 1], b[:, 2] > 0, b[:, 3] > 0
        n = len(b)
        bins.append({"bin": bin_label(lo, hi), "points": n,
                     "cos_median": float(np.median(cos)) if n else None,
                     "wrong": float((cos < WRONG_COS).mean()) if n else None,
                     "reversed": float((cos < 0).mean()) if n else None,
                     "interior": _share(cos, ~seam), "seam": _share(cos, seam),
                     "free": _share(cos, ~slow), "slow": _share(cos, slow),
                     "time_ratio": float(np.median(b[:, 4])) if n else None})
    return {"goals": len(gs), "points": len(a), "seed": seed, "bins": bins}
