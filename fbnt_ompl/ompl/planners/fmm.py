"""Fast-marching (FMM) baseline as an OMPL planner.

The travel time from the goal is solved by scikit-fmm on the map grid (refined so a cell is at
most half the robot radius) under the same speed model the neural field learns (the TSDF speed
S*, paper eq. 7) or unit speed; cells where the robot does not fit are masked. The path then
descends the interpolated travel time from the start to the goal. The whole computation counts
as planning time.

The travel-time solve and the descent's gradient field are single library calls that cannot be
interrupted. Before them the planner estimates their cost from the grid size
(:meth:`FMMPlanner.estimate_seconds`) and, when it knows its time limit (:attr:`FMMPlanner.time_limit`,
set by :func:`~fbnt_ompl.ompl.planners.sampling.plan_query` and the benchmark runner), returns TIMEOUT at
once if the estimate exceeds the time left. Between those calls, and every :data:`POLL_STEPS` descent
steps, it checks the termination condition and its own deadline.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Optional

import numpy as np

from fbnt_ompl.ompl import ob
from fbnt_ompl.field.config import SpeedConfig
from fbnt_ompl.field.speed import target_speed
from fbnt_ompl.core.geodesic import (POLL_STEPS, descent_gradient, descent_settings, follow_gradient,  # noqa: F401
                                     planning_problem, travel_time)
from fbnt_ompl.ompl.setup import array_to_path
from fbnt_ompl.core.paths import rdp
from fbnt_ompl.ompl.planners.base import PythonPlanner
from fbnt_ompl.core.world import GridWorld

log = logging.getLogger(__name__)

SECONDS_PER_CELL = 1.5e-7
"""First estimate of the uninterruptible cost (travel time plus the descent's gradient field) per cell of
the planning grid, in seconds. Measured on this project's 2-core machine with two trainings running:
1.6-2.3e-7 s on Willow Garage (344k cells), 1.5-2.2e-7 s on small_house (250k cells). Each planner
replaces it by what its own solves measure (:attr:`FMMPlanner.seconds_per_cell`)."""


class FMMPlanner(PythonPlanner):
    """Fast-marching baseline: scikit-fmm travel time from the goal, then gradient descent from the start.

    Settings (attributes): ``speed_model`` ("tsdf" = the neural field's target speed, or "unit"),
    ``step`` (descent step in metres, half a cell of the refined grid),
    ``max_steps`` (descent step budget), ``time_limit`` (seconds allowed per solve, or None),
    ``seconds_per_cell`` (the cost model of :meth:`estimate_seconds`).
    """

    SETTINGS = ("speed_model", "step", "max_steps", "robot_radius")

    def __init__(self, si: ob.SpaceInformation, world: GridWorld, robot_radius: float, speed_model: str = "tsdf",
                 speed_cfg: Optional["SpeedConfig"] = None):
        super().__init__(si, "FMM")
        if speed_model not in ("tsdf", "unit"):
            raise ValueError(f"FMM speed model {speed_model!r}: expected 'tsdf' or 'unit'")
        self.world = world
        self.robot_radius = float(robot_radius)
        self.speed_model = speed_model
        """"tsdf" (the learned field's target speed S*) or "unit" (speed 1 wherever the robot fits)."""
        cfg = speed_cfg or SpeedConfig()
        grid, speed, blocked = planning_problem(
            world, robot_radius, None if speed_model == "unit" else lambda sd: target_speed(sd, self.robot_radius, cfg))
        self.grid = grid
        """The refined grid the travel time is solved on."""
        self.step, self.max_steps = descent_settings(grid)
        """Descent step in metres, and the largest number of descent steps per query."""
        self.blocked = blocked
        """Cells where the robot disc does not fit (with half a planning cell of margin for the FCL model)."""
        self.speed = speed
        """Speed per planning cell (metres per time unit)."""
        self.last_time_field: Optional[np.ndarray] = None
        """Travel-time grid of the last query (for plots), or None."""
        self.time_limit: Optional[float] = None
        """Seconds each solve may take, or None (then only the termination condition stops it). With it, a solve
        returns TIMEOUT at once when :meth:`estimate_seconds` exceeds the time left, and stops at this deadline as
        at the termination condition (``ot.Benchmark`` evaluates its condition only every 0.1 s). ``plan_query``
        and the benchmark runner set it to their limit and it stays set; whoever calls ``ss.solve`` directly sets
        it (or None) to match."""
        self.seconds_per_cell = SECONDS_PER_CELL
        """Cost model of :meth:`estimate_seconds`: seconds per grid cell; after each solve that got through
        the travel time and the gradient field, the mean of its old value and the rate just measured."""

    def estimate_seconds(self) -> float:
        """Estimated seconds of the uninterruptible part of a solve: ``seconds_per_cell`` times the grid's cells."""
        return self.seconds_per_cell * self.grid.occupied.size

    def _solve(self, ptc) -> ob.PlannerStatus:
        t0 = time.perf_counter()
        deadline = t0 + self.time_limit if self.time_limit is not None else math.inf

        def stop() -> bool:
            return bool(ptc()) or time.perf_counter() >= deadline

        pdef = self.getProblemDefinition()
        invalid, start, goal = self.checked_query()
        if invalid is not None:
            return invalid
        estimate = self.estimate_seconds()
        if estimate > deadline - time.perf_counter() or stop():
            log.debug("FMM: estimated %.4f s, %.4f s left: timeout", estimate, deadline - time.perf_counter())
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        t_field = time.perf_counter()
        self.last_time_field = travel_time(self.grid, goal, self.speed, self.blocked)
        if stop():
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        grads = descent_gradient(self.grid, self.last_time_field)
        measured = (time.perf_counter() - t_field) / self.grid.occupied.size
        self.seconds_per_cell = 0.5 * (self.seconds_per_cell + measured)
        path, reached = follow_gradient(self.grid, grads, start, goal, self.step, self.max_steps, stop)
        log.debug("FMM: %d waypoints in %.3f s, reached=%s", len(path), time.perf_counter() - t0, reached)
        path = rdp(path, self.grid.resolution * 0.25)
        ompl_path = array_to_path(self._si, path)
        if reached and ompl_path.check():
            pdef.addSolutionPath(ompl_path)
            return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)
        if stop():
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        pdef.addSolutionPath(ompl_path, True, float(np.linalg.norm(path[-1] - goal)), self.getName())
        return ob.PlannerStatus(ob.PlannerStatus.APPROXIMATE_SOLUTION)

    def clear(self) -> None:  # noqa: D102 (OMPL API)
        super().clear()
        self.last_time_field = None
