"""Travel times on a grid by fast marching (scikit-fmm), and geodesic query lengths.

One solver for the FMM baseline planner, the learned objective's calibration, the field report's
"T against FMM" and its range bins: :func:`travel_time` masks cells where the robot does not fit,
uses a goal disc of 0.75 cell and second-order marching; :func:`arrival_times` runs it on a map's
planning grid from one source and :func:`read_times` reads the result at points.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import skfmm
from scipy import ndimage

from fbnt_ompl.core.world import GridWorld


def travel_time(grid: GridWorld, goal: np.ndarray, speed: np.ndarray, blocked: np.ndarray) -> np.ndarray:
    """Arrival time in seconds from ``goal`` (metres) on ``grid`` cell centres; ``inf`` where blocked/unreached.

    ``speed`` is in metres per second per cell ``[*shape]``; ``blocked`` marks masked cells.
    """
    centres = grid.cell_centres()  # [*shape, d]
    phi = np.linalg.norm(centres - goal, axis=-1) - 0.75 * grid.resolution
    if np.all(phi > 0):
        raise ValueError("goal lies outside the planning grid")
    phi = np.ma.MaskedArray(phi, mask=blocked & (phi > 0))
    t = skfmm.travel_time(phi, np.maximum(speed, 1e-6), dx=grid.resolution, order=2)
    t = np.ma.filled(t.astype(float), np.inf)
    t[phi.data <= 0] = 0.0  # inside the goal disc
    return t


def arrival_times(world: GridWorld, robot_radius: float, source: np.ndarray,
                  speed: Callable[[np.ndarray], np.ndarray] | None = None) -> tuple[GridWorld, np.ndarray]:
    """``(planning grid, arrival time [*shape])`` from ``source`` (metres) for a robot of ``robot_radius``:
    :func:`travel_time` on ``world.planning_grid`` with the cells where the robot does not fit masked; unit
    speed (times are lengths in metres), or ``speed`` (signed distance grid in metres -> m/s)."""
    grid = world.planning_grid(robot_radius)
    blocked = ~grid.robot_free_mask(robot_radius)
    s = np.ones(grid.occupied.shape) if speed is None else np.asarray(speed(grid.signed_distance_grid), float)
    return grid, travel_time(grid, np.asarray(source, float), s, blocked)


def read_times(grid: GridWorld, times: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``times`` (from :func:`travel_time` on ``grid``) at ``points [n, d]`` -> ``[n]``: linear interpolation
    over the reached cells around each point (``inf`` where none is reached)."""
    u = ((np.atleast_2d(points) - grid.origin) / grid.resolution - 0.5).T  # [d, n] cell-centre units
    fin = np.isfinite(times)
    val = ndimage.map_coordinates(np.where(fin, times, 0.0), u, order=1, mode="nearest")
    w = ndimage.map_coordinates(fin.astype(float), u, order=1, mode="nearest")
    out = np.full(len(val), np.inf)
    np.divide(val, w, out=out, where=w > 1e-9)
    return out


def geodesic_lengths(world: GridWorld, robot_radius: float, starts: np.ndarray, goals: np.ndarray,
                     speed: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """Shortest collision-free length in metres of each query ``starts[i] -> goals[i]`` (``[n, d]``) -> ``[n]``;
    with ``speed`` (signed distance grid in metres -> speed in m/s) the least travel time in seconds instead.

    :func:`arrival_times` from each start, read at the goal by :func:`read_times` (``inf`` when the goal is
    not reached).
    """
    out = np.full(len(np.atleast_2d(starts)), np.inf)
    for i, (s, g) in enumerate(zip(np.atleast_2d(starts), np.atleast_2d(goals))):
        grid, t = arrival_times(world, robot_radius, s, speed)
        out[i] = read_times(grid, t, np.asarray(g, float)[None])[0]
    return out
