"""Figures: the map, paths over it, and (for fields) contour lines over a speed background."""

from __future__ import annotations

import functools
import io
import os
from pathlib import Path
from typing import Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fbnt_ompl.core.errors import InputError  # noqa: E402
from fbnt_ompl.core.io import atomic_write, check_output_file  # noqa: E402
from fbnt_ompl.core.world import GridWorld  # noqa: E402

COLOURS = ("tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:cyan")


def draw_map(ax, world: GridWorld, background: Optional[np.ndarray] = None, cmap: str = "viridis") -> None:
    """Draw a 2D world (obstacles dark) on ``ax``; ``background`` ``[nx, ny]`` replaces the free-space shade."""
    if world.dim != 2:
        raise ValueError("only 2D worlds can be drawn")
    extent = [world.lo[0], world.hi[0], world.lo[1], world.hi[1]]
    if background is not None:
        im = ax.imshow(np.ma.masked_where(world.occupied, background).T, origin="lower", extent=extent, cmap=cmap)
        plt.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="speed")
        ax.imshow(np.ma.masked_where(~world.occupied, world.occupied).T, origin="lower", extent=extent,
                  cmap="gray_r", vmin=0, vmax=1.2)
    else:
        ax.imshow(world.occupied.T, origin="lower", extent=extent, cmap="gray_r", vmin=0, vmax=1.2)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")


def draw_paths(ax, paths: Sequence[np.ndarray], labels: Optional[Sequence[str]] = None,
               starts: Optional[np.ndarray] = None, goals: Optional[np.ndarray] = None) -> None:
    """Draw polylines ``[n, 2]`` in distinct colours, with start (circle) and goal (star) markers."""
    for k, p in enumerate(paths):
        p = np.asarray(p)
        if len(p) == 0:
            continue
        label = labels[k] if labels is not None else None
        ax.plot(p[:, 0], p[:, 1], "-", color=COLOURS[k % len(COLOURS)], lw=1.6, label=label)
    if starts is not None:
        ax.plot(np.asarray(starts)[:, 0], np.asarray(starts)[:, 1], "o", color="lime", mec="k", ms=6, ls="none")
    if goals is not None:
        ax.plot(np.asarray(goals)[:, 0], np.asarray(goals)[:, 1], "*", color="gold", mec="k", ms=10, ls="none")
    if labels is not None:
        ax.legend(loc="best", fontsize=8)


def crop_to_free(ax, world: GridWorld, margin: float = 0.5) -> None:
    """Zoom ``ax`` onto the bounding box of the free space (plus ``margin`` metres)."""
    free = np.argwhere(~world.occupied)
    if len(free) == 0:
        return
    lo = world.origin + free.min(axis=0) * world.resolution - margin
    hi = world.origin + (free.max(axis=0) + 1) * world.resolution + margin
    ax.set_xlim(max(lo[0], world.lo[0]), min(hi[0], world.hi[0]))
    ax.set_ylim(max(lo[1], world.lo[1]), min(hi[1], world.hi[1]))


def _figure_format(path: str | os.PathLike) -> str:
    """The matplotlib format of a figure file: its suffix, lower case; PNG for a name without one."""
    return Path(path).suffix.lstrip(".").lower() or "png"


def _backend_formats() -> dict[str, str]:
    """The formats the Agg backend knows: suffix -> description."""
    fig = plt.figure()
    try:
        return fig.canvas.get_supported_filetypes()
    finally:
        plt.close(fig)


@functools.lru_cache(maxsize=None)
def _format_problem(fmt: str) -> Optional[str]:
    """Why the backend cannot write ``fmt`` here (None if it can): unknown to it, or its writer fails on a tiny
    figure (a format that needs a program or library this machine lacks, such as LaTeX for PGF)."""
    if fmt not in _backend_formats():
        return "is not a format matplotlib writes"
    fig, ax = plt.subplots(figsize=(0.5, 0.5))
    ax.plot([0, 1], [0, 1])
    ax.set_title("T")
    try:
        fig.savefig(io.BytesIO(), format=fmt, dpi=20)
    except Exception as exc:  # noqa: BLE001 - any failure of the writer means the format cannot be used here
        return f"cannot be written on this machine ({str(exc).splitlines()[0][:160] if str(exc) else type(exc).__name__})"
    finally:
        plt.close(fig)
    return None


def figure_formats() -> list[str]:
    """File suffixes (without the dot) that :func:`save_figure` can write on this machine."""
    return sorted(fmt for fmt in _backend_formats() if _format_problem(fmt) is None)


def _check_format(path: str | os.PathLike, where: str) -> str:
    """The format of figure file ``path``; :class:`InputError` (naming ``where``) when it cannot be written here."""
    fmt = _figure_format(path)
    problem = _format_problem(fmt)
    if problem is not None:
        raise InputError(f"{where}: figure format '.{fmt}' {problem}; expected one of "
                         f"{', '.join('.' + f for f in figure_formats())}")
    return fmt


def check_figure_path(path: str | os.PathLike, what: str = "figure") -> Path:
    """Raise :class:`InputError` unless a figure can be written at ``path``: a writable place (as
    :func:`fbnt_ompl.core.io.check_output_file`) and a suffix the backend writes here. Call it before any long work."""
    path = check_output_file(path, what)
    _check_format(path, f"{what} {path}")
    return path


def save_figure(fig, path: str | os.PathLike, dpi: int = 120) -> None:
    """Save ``fig`` atomically in the format of the suffix of ``path`` (PNG without one) and close it.

    A format the backend cannot write is an :class:`InputError` before anything is written."""
    try:
        fmt = _check_format(path, str(path))
        with atomic_write(path, "wb") as fh:
            fig.savefig(fh, format=fmt, dpi=dpi, bbox_inches="tight")
    finally:
        plt.close(fig)


SLICES = 4
"""Horizontal sections a figure of a 3D world shows side by side."""


def slice_heights(world: GridWorld, n: int = SLICES) -> np.ndarray:
    """``n`` heights (metres) through the free space of a 3D world: the middles of ``n`` equal shares of the layers of
    cells that are each at least half as free as the freest layer (so not a floor, nor the margin below it). Over
    several runs of such layers (the storeys of a building) the heights are shared among the runs by their height."""
    free = (~world.occupied).mean(axis=(0, 1))  # [nz] free fraction of each layer
    free_z = np.flatnonzero(free >= 0.5 * free.max()) if free.max() > 0 else np.arange(len(free))
    k = free_z[np.minimum(((np.arange(n) + 0.5) * len(free_z) / n).astype(int), len(free_z) - 1)]  # [n] layers
    return world.origin[2] + (k + 0.5) * world.resolution


def plot_world_3d(world: GridWorld, path: str | os.PathLike, paths: Sequence[np.ndarray] = (),
                  labels: Optional[Sequence[str]] = None, starts=None, goals=None, title: str = "",
                  heights: Optional[Sequence[float]] = None) -> None:
    """A 3D world as horizontal sections side by side (obstacles dark, one panel per height of
    :func:`slice_heights`), each path drawn in plan view on every panel: solid where it passes within half a band of
    the panel's height, faint elsewhere; starts and goals marked on the panel nearest their height."""
    if world.dim != 3:
        raise ValueError("plot_world_3d draws 3D worlds")
    zs = np.asarray(heights if heights is not None else slice_heights(world), float)
    band = float(np.diff(np.sort(zs)).min()) / 2 if len(zs) > 1 else world.extent[2] / 2
    aspect = float(world.extent[1] / max(world.extent[0], 1e-9))
    fig, axes = plt.subplots(1, len(zs), figsize=(4.2 * len(zs), 4.2 * min(max(aspect, 0.3), 3.0) + 1.0),
                             squeeze=False)
    extent = [world.lo[0], world.hi[0], world.lo[1], world.hi[1]]
    marks = []  # (points [m, 3], the panel nearest each [m], marker, colour, size)
    for pts, marker, colour, size in ((starts, "o", "lime", 6), (goals, "*", "gold", 10)):
        if pts is not None:
            pts = np.asarray(pts, float).reshape(-1, 3)
            marks.append((pts, np.argmin(np.abs(pts[:, 2:3] - zs[None, :]), axis=1), marker, colour, size))
    for panel, (ax, z) in enumerate(zip(axes[0], zs)):
        layer = int(np.clip(np.floor((z - world.origin[2]) / world.resolution), 0, world.occupied.shape[2] - 1))
        ax.imshow(world.occupied[:, :, layer].T, origin="lower", extent=extent, cmap="gray_r", vmin=0, vmax=1.2)
        for k, p in enumerate(paths):
            p = np.asarray(p)
            if len(p) == 0:
                continue
            colour = COLOURS[k % len(COLOURS)]
            ax.plot(p[:, 0], p[:, 1], "-", color=colour, lw=0.8, alpha=0.3)
            near = np.where(np.abs(p[:, 2] - z) <= band, p[:, 1], np.nan)  # breaks the line outside the band
            ax.plot(p[:, 0], near, "-", color=colour, lw=1.6,
                    label=labels[k] if labels is not None and panel == 0 else None)
        for pts, nearest, marker, colour, size in marks:
            here = pts[nearest == panel]
            ax.plot(here[:, 0], here[:, 1], marker, color=colour, mec="k", ms=size, ls="none")
        ax.set_title(f"z = {z:.2f} m", fontsize=10)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
    if labels is not None:
        axes[0][0].legend(loc="best", fontsize=8)
    fig.suptitle(title or world.name)
    save_figure(fig, path)


def plot_world(world: GridWorld, path: str | os.PathLike, paths: Sequence[np.ndarray] = (),
               labels: Optional[Sequence[str]] = None, starts=None, goals=None, title: str = "") -> None:
    """One-call figure of a world with optional paths, cropped to the free space, written to ``path`` (a 3D world:
    :func:`plot_world_3d`, its horizontal sections)."""
    if world.dim == 3:
        plot_world_3d(world, path, paths, labels, starts, goals, title)
        return
    fig, ax = plt.subplots(figsize=(7, 7))
    draw_map(ax, world)
    draw_paths(ax, paths, labels, starts, goals)
    crop_to_free(ax, world)
    ax.set_title(title or world.name)
    save_figure(fig, path)


def field_grid(world: GridWorld, field, goal: np.ndarray, step: Optional[float] = None) -> tuple[np.ndarray, ...]:
    """``T(q, goal)`` and the predicted speed ``1/|grad_q T|`` on a grid of points over a 2D world.

    ``field`` is anything with ``time_and_grad(q, q_other)`` (a TimeField or its FastField); ``step``
    defaults to the larger of the map cell and a 300th of the longest side (metres). Returns
    ``xs [nx], ys [ny], T [nx, ny], speed [nx, ny]``.
    """
    step = step or max(world.resolution, float(world.extent.max()) / 300)
    xs = np.arange(world.lo[0] + step / 2, world.hi[0], step)
    ys = np.arange(world.lo[1] + step / 2, world.hi[1], step)
    q = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)  # [nx*ny, 2]
    t, g = field.time_and_grad(q, np.repeat(np.asarray(goal, float)[None], len(q), axis=0))
    speed = 1.0 / np.maximum(np.linalg.norm(g, axis=1), 1e-9)
    return xs, ys, t.reshape(len(xs), len(ys)), speed.reshape(len(xs), len(ys))


def plot_field(world: GridWorld, field, goal, path: str | os.PathLike, paths: Sequence[np.ndarray] = (),
               starts=None, title: str = "", levels: int = 25) -> None:
    """The paper's field figure: predicted speed as background, contour lines of T from ``goal``, paths on top."""
    xs, ys, t, speed = field_grid(world, field, goal)
    occ = world.is_occupied_cell(np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2))
    occ = occ.reshape(t.shape)
    fig, ax = plt.subplots(figsize=(8, 7))
    extent = [world.lo[0], world.hi[0], world.lo[1], world.hi[1]]
    im = ax.imshow(np.ma.masked_where(occ, speed).T, origin="lower", extent=extent, cmap="viridis",
                   vmin=0, vmax=float(np.percentile(speed[~occ], 99)) if (~occ).any() else 1)
    plt.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="predicted speed 1/|grad T|")
    ax.imshow(np.ma.masked_where(~world.occupied, world.occupied).T, origin="lower", extent=extent,
              cmap="gray_r", vmin=0, vmax=1.2)
    ax.contour(xs, ys, np.ma.masked_where(occ, t).T, levels=levels, colors="white", linewidths=0.6)
    goals = np.asarray(goal, float)[None]
    draw_paths(ax, paths, None, starts, goals)
    crop_to_free(ax, world)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_title(title or f"T from the goal on {world.name}")
    save_figure(fig, path)
