"""Moving AI grid benchmarks: ASCII ``.map`` grids and ``.scen`` scenario files.

Sturtevant, "Benchmarks for Grid-Based Pathfinding" (2012). ``.`` and ``G`` (and swamp ``S``) are
passable; everything else (``@``, ``O``, ``T``, ``W``) is blocked. Map row 0 is the top, so a scenario
cell ``(x, y)`` has its centre at ``((x + 0.5) c, (H - y - 0.5) c)`` in metres for cell size ``c``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.world import GridWorld, check_resolution

PASSABLE = set(".GS")


def load_movingai_map(path: str | os.PathLike, cell_size: float = 1.0, name: str | None = None) -> GridWorld:
    """Load a Moving AI ``.map``; ``cell_size`` is the side of one grid cell in metres."""
    path = Path(path)
    cell_size = check_resolution(cell_size, "cell size")
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        raise InputError(f"{path}: map file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read Moving AI map ({exc})") from None
    header = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        parts = lines[i].split()
        if len(parts) == 2:
            header[parts[0].lower()] = parts[1]
        i += 1
    try:
        h, w = int(header["height"]), int(header["width"])
    except (KeyError, ValueError):
        raise InputError(f"{path}: not a Moving AI map (expected 'type', 'height', 'width', 'map' header)") from None
    if h < 1 or w < 1:
        raise InputError(f"{path}: empty Moving AI map (height {h}, width {w}); expected at least one row and column")
    rows = [ln.rstrip("\r\n") for ln in lines[i + 1 : i + 1 + h]]
    if len(rows) != h or any(len(r) < w for r in rows):
        raise InputError(f"{path}: expected {h} rows of {w} cells after the 'map' line")
    blocked = np.array([[c not in PASSABLE for c in r[:w]] for r in rows], dtype=bool)  # [row, col]
    return GridWorld(
        occupied=np.flipud(blocked).T,
        resolution=float(cell_size),
        origin=np.zeros(2),
        name=name or path.stem,
        source=str(path),
        meta={"format": "movingai", "cell_size": float(cell_size), "grid_height": h},
    )


@dataclass
class Scenario:
    """One ``.scen`` line in metres: start, goal and the optimal 8-connected length."""

    start: np.ndarray
    """Start cell centre in metres, ``[2]``."""
    goal: np.ndarray
    """Goal cell centre in metres, ``[2]``."""
    optimal_length: float
    """Optimal 8-connected path length (diagonal sqrt(2), no corner cutting) in metres."""
    bucket: int
    """Moving AI difficulty bucket."""


def load_scenarios(path: str | os.PathLike, world: GridWorld) -> list[Scenario]:
    """Read a ``.scen`` file for ``world`` (a map loaded with :func:`load_movingai_map`)."""
    path = Path(path)
    c = world.resolution
    h = int(world.meta.get("grid_height", world.occupied.shape[1]))
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        raise InputError(f"{path}: scenario file not found") from None
    out = []
    for n, line in enumerate(lines, 1):
        parts = line.split()
        if not parts or parts[0].lower() == "version":
            continue
        if len(parts) < 9:
            raise InputError(f"{path}:{n}: expected 9 columns (bucket map w h sx sy gx gy optimal)")
        try:
            b, sx, sy, gx, gy = (int(parts[k]) for k in (0, 4, 5, 6, 7))
            opt = float(parts[8])
        except ValueError:
            raise InputError(f"{path}:{n}: non-numeric scenario column") from None
        start = np.array([(sx + 0.5) * c, (h - sy - 0.5) * c])
        goal = np.array([(gx + 0.5) * c, (h - gy - 0.5) * c])
        out.append(Scenario(start=start, goal=goal, optimal_length=opt * c, bucket=b))
    return out
