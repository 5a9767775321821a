"""The benchmark's figures (on :mod:`fbnt_ompl.core.plot`): time and length distributions per planner, and one query's
paths over the map."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import numpy as np

from fbnt_ompl.ompl.records import RunRecord
from fbnt_ompl.core.world import GridWorld

def plot_distributions(records: list[RunRecord], planners: list[str], plot_dir: Path, time_limit: float) -> list[Path]:
    """Box plots of planning time (all runs) and path length (successful runs) per planner: ``[time.png, length.png]``."""
    import matplotlib.pyplot as plt

    from fbnt_ompl.core.plot import save_figure

    written = []
    for what, unit, getter, only_ok in (("time", "s", lambda r: r.time, False), ("length", "m", lambda r: r.path_len, True)):
        data = [[getter(r) for r in records if r.planner == p and (r.success or not only_ok)
                 and getter(r) is not None and math.isfinite(getter(r))] for p in planners]
        fig, ax = plt.subplots(figsize=(1.6 + 1.2 * len(planners), 4))
        ax.boxplot([d if d else [np.nan] for d in data], showfliers=True)
        ax.set_xticks(range(1, len(planners) + 1), planners, rotation=20)
        if what == "time":
            ax.set_ylabel("planning time [s] (all runs)")
            ax.axhline(time_limit, color="r", lw=0.8, ls="--", label="time limit")
            if any(d for d in data) and min(min(d) for d in data if d) > 0:
                ax.set_yscale("log")
            ax.legend(loc="best", fontsize=8)
        else:
            ax.set_ylabel("path length [m] (successful runs)")
        ax.set_title(f"{what} per planner")
        ax.grid(alpha=0.3)
        path = plot_dir / f"{what}.png"
        save_figure(fig, path)
        written.append(path)
    return written


def plot_query(world: GridWorld, records: list[RunRecord], planners: list[str], queries: np.ndarray,
                plot_dir: Path) -> Optional[Path]:
    """One query over the map with every planner's path; the first solved by all (else by most)."""
    import matplotlib.pyplot as plt

    from fbnt_ompl.core.plot import save_figure

    if len(queries) == 0:
        return None
    d = world.dim
    counts = np.zeros(len(queries), int)
    for r in records:
        counts[r.query] += r.success
    spread = np.linalg.norm(queries[:, :d] - queries[:, d:], axis=1)
    qi = int(np.lexsort((-spread, -counts))[0])  # most planners succeeded, then start and goal farthest apart
    occ = world.occupied if d == 2 else world.occupied.any(axis=2)
    fig, ax = plt.subplots(figsize=(7, 7 * occ.shape[1] / max(occ.shape[0], 1) + 0.5))
    ax.imshow(occ.T, origin="lower", cmap="gray_r", interpolation="nearest",
              extent=(world.lo[0], world.hi[0], world.lo[1], world.hi[1]))
    colours = plt.get_cmap("tab10")
    for k, p in enumerate(planners):
        rec = next((r for r in records if r.planner == p and r.query == qi), None)
        if rec is None or rec.path is None:
            continue
        label = f"{p} ({rec.path_len:.2f} m{'' if rec.success else ', failed'})"
        lw = 1.2 + 3.0 * (len(planners) - 1 - k) / max(len(planners) - 1, 1)  # earlier ones wider: overlaps stay visible
        ax.plot(rec.path[:, 0], rec.path[:, 1], "-" if rec.success else ":", color=colours(k % 10), lw=lw,
                alpha=0.85, label=label, solid_capstyle="round")
    free = np.argwhere(~occ)
    if len(free):  # zoom on the free space (maps often have wide unknown margins)
        lo = world.lo[:2] + free.min(axis=0) * world.resolution
        hi = world.lo[:2] + (free.max(axis=0) + 1) * world.resolution
        pad = 0.03 * float(np.max(hi - lo))
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    q = queries[qi]
    ax.plot(q[0], q[1], "o", color="limegreen", ms=9, mec="k", label="start")
    ax.plot(q[d], q[d + 1], "*", color="red", ms=13, mec="k", label="goal")
    ax.set_title(f"{world.name}: query {qi} ({counts[qi]}/{len(planners)} planners succeeded)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    path = plot_dir / f"query_{qi:03d}.png"
    save_figure(fig, path)
    return path
