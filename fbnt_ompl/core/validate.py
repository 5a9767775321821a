"""The project's one path validator: every success counted anywhere is its verdict.

A path is valid when every waypoint is inside the map bounds, it starts at the query start and
ends at the query goal (within ``tolerance`` metres), and the robot disc/sphere is collision-free
in the shared FCL model at dense points along every segment (step at most a quarter of the robot
radius or half a cell).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from fbnt_ompl.core.collision import CollisionModel, motion_resolution
from fbnt_ompl.core.paths import densify, path_length, turning_angle
from fbnt_ompl.core.world import GridWorld


@dataclass
class Verdict:
    """The validator's judgement of one path, with its metrics."""

    valid: bool
    """True when the path passes every check."""
    reason: str
    """Empty when valid, else why not (the first failed check)."""
    length: float
    """Path length in metres."""
    min_clearance: float
    """Smallest distance in metres from the robot surface to an obstacle along the path (<= 0 if colliding)."""
    n_waypoints: int
    """Number of waypoints."""
    turning: float
    """Total turning angle in radians (sum of angles between consecutive segments)."""

    def to_dict(self) -> dict:
        """Plain dict for JSON."""
        return asdict(self)


class Validator:
    """Judges paths for one world and robot radius; reuse it across many paths."""

    def __init__(self, world: GridWorld, robot_radius: float, collision: CollisionModel | None = None,
                 tolerance: float | None = None):
        self.world = world
        self.robot_radius = float(robot_radius)
        self.collision = collision or CollisionModel(world, robot_radius)
        self.step = motion_resolution(world, robot_radius)
        """Dense check step in metres."""
        self.tolerance = tolerance if tolerance is not None else max(world.resolution, 1e-3)
        """How far in metres the path's ends may be from the query's start and goal."""

    def __call__(self, path, start=None, goal=None) -> Verdict:
        """Verdict for ``path`` ``[n, d]`` against the query ``start``/``goal`` (skipped when None)."""
        p = np.asarray(path, float) if path is not None else np.zeros((0, self.world.dim))
        if p.ndim != 2 or p.shape[1] != self.world.dim or len(p) == 0:
            return Verdict(False, f"path has shape {p.shape}, expected [n, {self.world.dim}]", 0.0, -np.inf, len(p), 0.0)
        length, turning = path_length(p), turning_angle(p)

        def fail(reason: str, clearance: float = -np.inf) -> Verdict:
            return Verdict(False, reason, length, clearance, len(p), turning)

        if not np.all(np.isfinite(p)):
            return fail("path has non-finite coordinates")
        for label, q in (("start", start), ("goal", goal)):
            if q is not None and not np.all(np.isfinite(np.asarray(q, float))):
                return fail(f"query {label} has non-finite coordinates")
        if not np.all(self.world.in_bounds(p)):
            k = int(np.flatnonzero(~self.world.in_bounds(p))[0])
            return fail(f"waypoint {k} {np.round(p[k], 3).tolist()} is outside the map bounds")
        if start is not None and np.linalg.norm(p[0] - np.asarray(start, float)) > self.tolerance:
            return fail(f"path starts {np.linalg.norm(p[0] - start):.3f} m from the start")
        if goal is not None and np.linalg.norm(p[-1] - np.asarray(goal, float)) > self.tolerance:
            return fail(f"path ends {np.linalg.norm(p[-1] - goal):.3f} m from the goal")
        dense = densify(p, self.step)
        for q in dense:
            if self.collision.in_collision(q):
                return fail(f"robot collides at {np.round(q, 3).tolist()}", clearance=0.0)
        clearance = self.min_clearance(dense)
        return Verdict(True, "", length, clearance, len(p), turning)

    def min_clearance(self, dense: np.ndarray) -> float:
        """Smallest FCL clearance in metres over points already known collision-free.

        The batched distance field picks the candidates: only points whose grid distance is within
        one cell of the smallest are queried in FCL.
        """
        d = self.world.distance(dense) - self.robot_radius
        near = dense[d <= d.min() + 2 * self.world.resolution]
        return float(min(self.collision.clearance(q) for q in near))
