"""Start/goal query sets: seeded sampling in the robot's free space, JSON and ``.scen`` I/O.

A query is ``[sx, sy, gx, gy]`` (or with z in 3D), in metres.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from fbnt_ompl.collision import CollisionModel
from fbnt_ompl.errors import InputError
from fbnt_ompl.io import write_json
from fbnt_ompl.world import GridWorld


def sample_free_points(world: GridWorld, robot_radius: float, n: int, rng: np.random.Generator,
                       collision: CollisionModel | None = None, labels: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points where the robot fits and their component labels.

    Points are drawn in the cells of ``world.planning_grid(robot_radius)`` that keep the robot clear
    (:meth:`GridWorld.robot_free_mask`), then confirmed by FCL. ``labels`` are that grid's components.
    """
    collision = collision or CollisionModel(world, robot_radius)
    grid = world.planning_grid(robot_radius)
    labels = grid.components(robot_radius) if labels is None else labels
    if labels.shape != grid.occupied.shape:
        raise ValueError(f"component labels {labels.shape} do not match the planning grid {grid.occupied.shape}")
    cells = np.argwhere(labels > 0)
    if len(cells) == 0:
        raise InputError(f"map '{world.name}': no free space fits a robot of radius {robot_radius} m")
    pts, labs = [], []
    while sum(len(p) for p in pts) < n:
        pick = cells[rng.integers(len(cells), size=2 * n + 16)]
        q = grid.origin + (pick + rng.uniform(0.25, 0.75, size=pick.shape)) * grid.resolution
        ok = np.array([not collision.in_collision(x) for x in q])
        pts.append(q[ok])
        labs.append(labels[tuple(pick[ok].T)])
    return np.concatenate(pts)[:n], np.concatenate(labs)[:n]


def sample_queries(world: GridWorld, robot_radius: float, n: int, seed: int = 0, min_separation: float | None = None,
                   collision: CollisionModel | None = None) -> np.ndarray:
    """``n`` seeded start/goal pairs ``[n, 2d]`` in one connected component each, at least ``min_separation`` apart.

    ``min_separation`` defaults to a tenth of the map's diagonal (metres). Both ends lie in one
    component of the robot's free cells on the planning grid (see :func:`sample_free_points`), so
    each is reachable from the other.
    """
    if n < 0:
        raise InputError(f"number of queries {n}: expected >= 0")
    rng = np.random.default_rng(seed)
    collision = collision or CollisionModel(world, robot_radius)
    labels = world.planning_grid(robot_radius).components(robot_radius)
    if min_separation is None:
        min_separation = 0.1 * float(np.linalg.norm(world.extent))
    out = []
    attempts = 0
    while len(out) < n:
        attempts += 1
        if attempts > 200:
            raise InputError(f"map '{world.name}': could not find {n} query pairs {min_separation:.2f} m apart")
        m = 4 * (n - len(out)) + 8
        s, ls = sample_free_points(world, robot_radius, m, rng, collision, labels)
        g, lg = sample_free_points(world, robot_radius, m, rng, collision, labels)
        ok = (ls == lg) & (np.linalg.norm(s - g, axis=1) >= min_separation)
        out.extend(np.hstack([s[ok], g[ok]]))
    return np.array(out[:n]).reshape(n, 2 * world.dim)


def save_queries(path: str | os.PathLike, queries: np.ndarray) -> None:
    """Write queries as a JSON list of ``[sx, sy, gx, gy]``, atomically."""
    write_json(path, np.round(np.asarray(queries, float), 6).tolist())


def load_queries(path: str | os.PathLike, world: GridWorld) -> np.ndarray:
    """Read queries ``[n, 2d]`` from JSON (list of ``[sx, sy, gx, gy]``) or a Moving AI ``.scen``."""
    path = Path(path)
    if path.suffix.lower() == ".scen":
        from fbnt_ompl.maps.movingai import load_scenarios

        sc = load_scenarios(path, world)
        return np.array([np.concatenate([s.start, s.goal]) for s in sc]).reshape(-1, 4)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: queries file not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not valid JSON ({exc})") from None
    width = 2 * world.dim
    if isinstance(data, list) and data and isinstance(data[0], dict):
        data = [list(d.get("start", [])) + list(d.get("goal", [])) for d in data]
    try:
        arr = np.asarray(data, dtype=float).reshape(len(data), -1) if isinstance(data, list) else None
    except (TypeError, ValueError):
        arr = None
    if arr is None or (len(arr) and arr.shape[1] != width):
        raise InputError(f"{path}: expected a JSON list of [{', '.join(['sx', 'sy', 'sz'][:world.dim] + ['gx', 'gy', 'gz'][:world.dim])}]")
    return arr.reshape(-1, width)
