"""Travel times on a grid by fast marching (scikit-fmm), and geodesic query lengths.

One solver for the FMM baseline planner, the learned objective's calibration, the field report's
"T against FMM" and its range bins: :func:`travel_time` masks cells where the robot does not fit,
uses a goal disc of 0.75 cell and second-order marching; :func:`arrival_times` runs it on a map's
planning grid from one source and :func:`read_times` reads the result at points. :func:`descend` follows
the interpolated travel time down to its source (the FMM baseline's path, and the reference path of the path-quality
figures).
"""

from __future__ import annotations

from typing import Callable, Optional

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


def planning_problem(world: GridWorld, robot_radius: float, speed: Callable[[np.ndarray], np.ndarray] | None = None
                     ) -> tuple[GridWorld, np.ndarray, np.ndarray]:
    """``(planning grid, speed [*shape], blocked [*shape])`` that :func:`travel_time` solves for a robot of
    ``robot_radius``: ``world.planning_grid``, unit speed (times are lengths in metres) or ``speed`` (signed distance
    grid in metres -> m/s), and the cells where the robot does not fit."""
    grid = world.planning_grid(robot_radius)
    blocked = ~grid.robot_free_mask(robot_radius)
    s = np.ones(grid.occupied.shape) if speed is None else np.asarray(speed(grid.signed_distance_grid), float)
    return grid, s, blocked


def arrival_times(world: GridWorld, robot_radius: float, source: np.ndarray,
                  speed: Callable[[np.ndarray], np.ndarray] | None = None) -> tuple[GridWorld, np.ndarray]:
    """``(planning grid, arrival time [*shape])`` from ``source`` (metres): :func:`travel_time` on the
    :func:`planning_problem` of ``world``, ``robot_radius`` and ``speed``."""
    grid, s, blocked = planning_problem(world, robot_radius, speed)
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


POLL_STEPS = 8
"""Descent steps between two checks of the termination condition (of :func:`follow_gradient`; one step costs about 0.1 ms)."""


def descent_settings(grid: GridWorld) -> tuple[float, int]:
    """``(step in metres, largest number of steps)`` of the descent down a travel time on ``grid``: half a cell, and
    20 times the sum of the grid's sides."""
    return 0.5 * grid.resolution, 20 * int(sum(grid.occupied.shape))


def descent_gradient(grid: GridWorld, time_field: np.ndarray) -> Optional[np.ndarray]:
    """Gradient ``[d, *shape]`` of the travel time with masked cells filled in, or None when nothing was reached.

    Masked cells take the time of the nearest reached cell plus their distance to it (unit
    slowness), so the field stays smooth at the mask's edge and gently points away from obstacles.
    """
    finite = np.isfinite(time_field)
    if not finite.any():
        return None
    dist, nearest = ndimage.distance_transform_edt(~finite, return_indices=True)
    t = time_field[tuple(nearest)] + dist * grid.resolution
    return np.stack(np.gradient(t, grid.resolution), axis=0)


def follow_gradient(grid: GridWorld, grads: Optional[np.ndarray], start: np.ndarray, goal: np.ndarray, step: float,
                    max_steps: int, should_stop: Callable[[], bool]) -> tuple[np.ndarray, bool]:
    """Follow ``-grads`` (from :func:`descent_gradient`) from ``start`` in steps of ``step`` metres.

    Returns the path ``[n, d]`` and whether it reached ``goal``. ``should_stop`` is checked before the
    first step and then every :data:`POLL_STEPS` steps; when it returns True the path so far is returned.
    """
    if grads is None:
        return start[None], False
    shape = np.array(grads.shape[1:])
    res = grid.resolution
    q = start.astype(float).copy()
    pts = [q.copy()]
    reach = max(1.5 * res, step)
    for k in range(max_steps):
        if np.linalg.norm(q - goal) <= reach:
            pts.append(goal.astype(float).copy())
            return np.array(pts), True
        if k % POLL_STEPS == 0 and should_stop():
            break
        g = _interp_vector(grads, (q - grid.origin) / res - 0.5, shape)
        n = np.linalg.norm(g)
        if not np.isfinite(n) or n < 1e-12:
            break
        q = q - step * g / n
        pts.append(q.copy())
    return np.array(pts), False


def descend(grid: GridWorld, time_field: np.ndarray, start: np.ndarray, goal: np.ndarray, step: float,
            max_steps: int, should_stop: Callable[[], bool]) -> tuple[np.ndarray, bool]:
    """Follow ``-grad T`` from ``start`` in steps of ``step`` metres; returns the path ``[n, d]`` and whether it reached ``goal``.

    :func:`descent_gradient` then :func:`follow_gradient`.
    """
    return follow_gradient(grid, descent_gradient(grid, time_field), start, goal, step, max_steps, should_stop)


def _interp_vector(field: np.ndarray, x: np.ndarray, shape: np.ndarray) -> np.ndarray:
    """Multilinear interpolation of ``field`` ``[c, *shape]`` at fractional cell index ``x`` ``[d]``."""
    x = np.clip(x, 0, shape - 1.000001)
    i0 = np.floor(x).astype(int)
    f = x - i0
    d = len(x)
    out = np.zeros(field.shape[0])
    for corner in range(1 << d):
        bits = [(corner >> a) & 1 for a in range(d)]
        w = np.prod([f[a] if b else 1 - f[a] for a, b in enumerate(bits)])
        idx = tuple(min(i0[a] + b, shape[a] - 1) for a, b in enumerate(bits))
        out += w * field[(slice(None),) + idx]
    return out
