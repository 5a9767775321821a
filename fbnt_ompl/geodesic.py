"""Travel times on a grid by fast marching (scikit-fmm), and geodesic query lengths.

One solver for the FMM baseline planner, the learned objective's calibration and the field report's
range bins: :func:`travel_time` masks cells where the robot does not fit, uses a goal disc of 0.75
cell and second-order marching.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import skfmm
from scipy import ndimage

from fbnt_ompl.world import GridWorld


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



def geodesic_lengths(world: GridWorld, robot_radius: float, starts: np.ndarray, goals: np.ndarray,
                     speed: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """Shortest collision-free length in metres of each query ``starts[i] -> goals[i]`` (``[n, d]``) -> ``[n]``;
    with ``speed`` (signed distance grid in metres -> speed in m/s) the least travel time in seconds instead.

    FMM from each start on the planning grid, with the cells where the robot does not fit
    masked (``inf`` when the goal is not reached), read at the goal by linear interpolation of the
    reached cells.
    """
    grid = world.planning_grid(robot_radius)
    blocked = ~grid.robot_free_mask(robot_radius)
    speed = np.ones(grid.occupied.shape) if speed is None else np.asarray(speed(grid.signed_distance_grid), float)
    out = np.full(len(starts), np.inf)
    for i, (s, g) in enumerate(zip(np.atleast_2d(starts), np.atleast_2d(goals))):
        t = travel_time(grid, np.asarray(s, float), speed, blocked)
        u = (np.asarray(g, float) - grid.origin) / grid.resolution - 0.5  # [d] cell-centre units
        fin = np.isfinite(t)
        val = ndimage.map_coordinates(np.where(fin, t, 0.0), u[:, None], order=1, mode="nearest")[0]
        w = ndimage.map_coordinates(fin.astype(float), u[:, None], order=1, mode="nearest")[0]
        out[i] = val / w if w > 1e-9 else np.inf  # average of the reached corners around the goal
    return out
