"""Start/goal query sets: seeded sampling in the robot's free space, JSON and ``.scen`` I/O.

A query is ``[sx, sy, gx, gy]`` (or with z in 3D), in metres.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from fbnt_ompl.core.collision import CollisionModel
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.io import write_json
from fbnt_ompl.core.world import GridWorld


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


def check_query(world: GridWorld, collision: CollisionModel, start, goal, index: int | None = None) -> None:
    """Raise :class:`InputError` when the start or goal is not ``world.dim`` finite coordinates, lies outside the
    map or puts the robot of ``collision`` in collision."""
    where = f"query {index}: " if index is not None else ""
    for label, q in (("start", start), ("goal", goal)):
        q = np.asarray(q, float)
        if q.shape != (world.dim,):
            raise InputError(f"{where}{label} {q.tolist()}: expected {world.dim} coordinates")
        if not np.all(np.isfinite(q)):
            raise InputError(f"{where}{label} {q.tolist()}: expected finite coordinates")
        if not world.in_bounds(q[None])[0]:
            raise InputError(f"{where}{label} {q.tolist()} is outside the map "
                             f"[{world.lo.round(3).tolist()}, {world.hi.round(3).tolist()}]")
        if collision.in_collision(q):
            raise InputError(f"{where}{label} {q.tolist()} is in collision for a robot of radius "
                             f"{collision.robot_radius} m")


def check_queries(world: GridWorld, collision: CollisionModel, queries: np.ndarray, source: str = "") -> None:
    """:func:`check_query` for every row of ``queries`` ``[n, 2d]``; an empty set is an InputError too."""
    where = f"{source}: " if source else ""
    if len(queries) == 0:
        raise InputError(f"{where}no queries (expected at least one start/goal pair)")
    d = world.dim
    for k, q in enumerate(queries):
        try:
            check_query(world, collision, q[:d], q[d:], index=k if len(queries) > 1 else None)
        except InputError as exc:
            raise InputError(f"{where}{exc}") from None


def save_queries(path: str | os.PathLike, queries: np.ndarray) -> None:
    """Write queries as a JSON list of ``[sx, sy, gx, gy]``, atomically."""
    write_json(path, np.round(np.asarray(queries, float), 6).tolist())


def load_queries(path: str | os.PathLike, world: GridWorld) -> np.ndarray:
    """Read queries ``[n, 2d]`` from JSON (a list of ``[sx, sy, gx, gy]`` or of records with ``start`` and
    ``goal``, as ``plan --json`` writes) or a Moving AI ``.scen``. Malformed files are an InputError."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a folder, expected a queries file (JSON or .scen)")
    if not path.exists():
        raise InputError(f"{path}: queries file not found")
    if path.suffix.lower() == ".scen":
        from fbnt_ompl.core.maps.movingai import load_scenarios

        try:
            sc = load_scenarios(path, world)
        except UnicodeDecodeError:
            raise InputError(f"{path}: not a text file, expected a Moving AI .scen") from None
        return np.array([np.concatenate([s.start, s.goal]) for s in sc]).reshape(-1, 2 * world.dim)
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"{path}: not valid JSON ({str(exc)[:120]})") from None
    names = ["sx", "sy", "sz"][:world.dim] + ["gx", "gy", "gz"][:world.dim]
    expected = f"{path}: expected a JSON list of [{', '.join(names)}] or of records with 'start' and 'goal'"
    if not isinstance(data, list):
        raise InputError(expected)
    rows = []
    for k, item in enumerate(data):
        if isinstance(item, dict):
            if not isinstance(item.get("start"), list) or not isinstance(item.get("goal"), list):
                raise InputError(f"{expected} (item {k} lacks them)")
            item = item["start"] + item["goal"]
        if not isinstance(item, list) or len(item) != 2 * world.dim or \
                not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in item):
            raise InputError(f"{expected} (item {k} is {json.dumps(item)[:60]})")
        rows.append(item)
    return np.array(rows, float).reshape(-1, 2 * world.dim)
