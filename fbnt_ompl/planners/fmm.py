"""Fast-marching (FMM) baseline as an OMPL planner.

The travel time from the goal is solved by scikit-fmm on the map grid (refined so a cell is at
most half the robot radius) under the same speed model the neural field learns (the TSDF speed
S*, paper eq. 7) or unit speed; cells where the robot does not fit are masked. The path then
descends the interpolated travel time from the start to the goal. The whole computation counts
as planning time, and the termination condition is checked throughout the descent.
"""

from __future__ import annotations

import logging
import time
from typing import Callable, Optional

import numpy as np
from scipy import ndimage

from fbnt_ompl._ompl import ob
from fbnt_ompl.field.config import SpeedConfig
from fbnt_ompl.field.speed import target_speed
from fbnt_ompl.geodesic import travel_time  # noqa: F401 (re-exported: the baseline's solver)
from fbnt_ompl.ompl_setup import array_to_path, state_to_array
from fbnt_ompl.paths import rdp
from fbnt_ompl.world import GridWorld

log = logging.getLogger(__name__)


def descend(grid: GridWorld, time_field: np.ndarray, start: np.ndarray, goal: np.ndarray, step: float,
            max_steps: int, should_stop: Callable[[], bool]) -> tuple[np.ndarray, bool]:
    """Follow ``-grad T`` from ``start`` in steps of ``step`` metres; returns the path ``[n, d]`` and whether it reached ``goal``.

    Masked cells take the time of the nearest reached cell plus their distance to it (unit
    slowness), so the field stays smooth at the mask's edge and gently points away from obstacles.
    """
    finite = np.isfinite(time_field)
    if not finite.any():
        return start[None], False
    dist, nearest = ndimage.distance_transform_edt(~finite, return_indices=True)
    t = time_field[tuple(nearest)] + dist * grid.resolution
    grads = np.stack(np.gradient(t, grid.resolution), axis=0)  # [d, *shape]
    shape = np.array(t.shape)
    res = grid.resolution
    q = start.astype(float).copy()
    pts = [q.copy()]
    reach = max(1.5 * res, step)
    for k in range(max_steps):
        if np.linalg.norm(q - goal) <= reach:
            pts.append(goal.astype(float).copy())
            return np.array(pts), True
        if k % 64 == 0 and should_stop():
            break
        g = _interp_vector(grads, (q - grid.origin) / res - 0.5, shape)
        n = np.linalg.norm(g)
        if not np.isfinite(n) or n < 1e-12:
            break
        q = q - step * g / n
        pts.append(q.copy())
    return np.array(pts), False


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


class FMMPlanner(ob.Planner):
    """Fast-marching baseline: scikit-fmm travel time from the goal, then gradient descent from the start.

    Settings (attributes): ``speed_model`` ("tsdf" = the neural field's target speed, or "unit"),
    ``step`` (descent step in metres, half a cell of the refined grid),
    ``max_steps`` (descent step budget).
    """

    def __init__(self, si: ob.SpaceInformation, world: GridWorld, robot_radius: float, speed_model: str = "tsdf",
                 speed_cfg: Optional["SpeedConfig"] = None):
        super().__init__(si, "FMM")
        if speed_model not in ("tsdf", "unit"):
            raise ValueError(f"FMM speed model {speed_model!r}: expected 'tsdf' or 'unit'")
        self._si = si
        self.world = world
        self.robot_radius = float(robot_radius)
        self.speed_model = speed_model
        """"tsdf" (the learned field's target speed S*) or "unit" (speed 1 wherever the robot fits)."""
        self.grid = world.planning_grid(robot_radius)
        """The refined grid the travel time is solved on."""
        self.step = 0.5 * self.grid.resolution
        """Descent step in metres."""
        self.max_steps = 20 * int(sum(self.grid.occupied.shape))
        """Largest number of descent steps per query."""
        sd = self.grid.signed_distance_grid
        self.blocked = ~self.grid.robot_free_mask(self.robot_radius)
        """Cells where the robot disc does not fit (with half a planning cell of margin for the FCL model)."""
        if speed_model == "unit":
            self.speed = np.ones_like(sd)
        else:
            self.speed = target_speed(sd, self.robot_radius, speed_cfg or SpeedConfig())
        """Speed per planning cell (metres per time unit)."""
        self.last_time_field: Optional[np.ndarray] = None
        """Travel-time grid of the last query (for plots), or None."""

    def solve(self, ptc) -> ob.PlannerStatus:  # noqa: D102 (OMPL API)
        try:
            return self._solve(ptc)
        except Exception as exc:  # OMPL convention: log and return a status, never throw
            log.exception("FMM planner crashed: %s", exc)
            return ob.PlannerStatus(ob.PlannerStatus.CRASH)

    def _solve(self, ptc) -> ob.PlannerStatus:
        pdef = self.getProblemDefinition()
        d = self.world.dim
        pis = self.getPlannerInputStates()
        st = pis.nextStart()
        if st is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        start = state_to_array(st, d)
        goal_obj = pdef.getGoal()
        if hasattr(goal_obj, "getState"):
            goal = state_to_array(goal_obj.getState(), d)
        else:
            gs = self._si.allocState()
            goal_obj.sampleGoal(gs)
            goal = state_to_array(gs, d)
        if not self._si.isValid(st):
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        t0 = time.perf_counter()
        self.last_time_field = travel_time(self.grid, goal, self.speed, self.blocked)
        if ptc():
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        path, reached = descend(self.grid, self.last_time_field, start, goal, self.step, self.max_steps, ptc)
        log.debug("FMM: %d waypoints in %.3f s, reached=%s", len(path), time.perf_counter() - t0, reached)
        path = rdp(path, self.grid.resolution * 0.25)
        ompl_path = array_to_path(self._si, path)
        if reached and ompl_path.check():
            pdef.addSolutionPath(ompl_path)
            return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)
        if ptc():
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        pdef.addSolutionPath(ompl_path, True, float(np.linalg.norm(path[-1] - goal)), self.getName())
        return ob.PlannerStatus(ob.PlannerStatus.APPROXIMATE_SOLUTION)

    def clear(self) -> None:  # noqa: D102 (OMPL API)
        super().clear()
        self.last_time_field = None
