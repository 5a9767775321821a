"""Grid A* baseline as an OMPL planner: what a Nav2 user's NavFn / Smac 2D planner does on a costmap.

The costmap (:class:`~fbnt_ompl.core.gridastar.CostMap`: the planning grid's cells where the robot fits, costing
``1 / S*`` under the TSDF speed, or 1 for length) is built once, when the planner is made, and kept across queries
and ``clear()``, as a costmap is; its build time is reported beside the planning times
(:attr:`GridAStarPlanner.build_s`), like LazyPRM's roadmap. A solve is one compiled A* search
(:meth:`~fbnt_ompl.core.gridastar.CostMap.search`); the path passes OMPL's motion checks or is handed back as
approximate; a search that cannot reach the goal's cell reports INFEASIBLE (on this grid).
"""

from __future__ import annotations

import logging
import time
from typing import Optional

import numpy as np

from fbnt_ompl.core.gridastar import CostMap
from fbnt_ompl.core.world import GridWorld
from fbnt_ompl.field.config import SpeedConfig
from fbnt_ompl.field.speed import target_speed
from fbnt_ompl.ompl import ob
from fbnt_ompl.ompl.planners.base import PythonPlanner
from fbnt_ompl.ompl.setup import array_to_path

log = logging.getLogger(__name__)


def build_costmap(world: GridWorld, robot_radius: float, speed_model: str = "tsdf",
                  speed_cfg: Optional[SpeedConfig] = None) -> CostMap:
    """The costmap of :class:`GridAStarPlanner`: cells cost ``1 / S*`` under the TSDF speed of ``speed_cfg`` (default
    :class:`~fbnt_ompl.field.config.SpeedConfig`) for ``speed_model="tsdf"``, 1 for ``"unit"``."""
    if speed_model not in ("tsdf", "unit"):
        raise ValueError(f"gridastar speed model {speed_model!r}: expected 'tsdf' or 'unit'")
    cfg = speed_cfg or SpeedConfig()
    speed = None if speed_model == "unit" else (lambda sd: target_speed(sd, float(robot_radius), cfg))
    return CostMap.build(world, robot_radius, speed, speed_model)


class GridAStarPlanner(PythonPlanner):
    """A* on the planning grid (8-connected in 2D, 26 in 3D) under the TSDF speed's cost or unit cost.

    Settings (attributes): ``speed_model`` ("tsdf": cells cost 1 / S*, the travel-time objective; "unit": length),
    ``robot_radius``, ``resolution`` (the planning grid's cell, metres), ``build_s`` (seconds the costmap took).
    """

    SETTINGS = ("speed_model", "robot_radius", "resolution", "build_s")

    def __init__(self, si: ob.SpaceInformation, world: GridWorld, robot_radius: float, speed_model: str = "tsdf",
                 speed_cfg: Optional[SpeedConfig] = None, costmap: Optional[CostMap] = None):
        super().__init__(si, "GridAStar")
        self.robot_radius = float(robot_radius)
        self.speed_model = speed_model
        """"tsdf" (cells cost 1 / S*, the learned field's target speed) or "unit" (path length)."""
        if costmap is not None and costmap.speed_model != speed_model:
            raise ValueError(f"gridastar: a {costmap.speed_model!r} costmap given for speed model {speed_model!r}")
        self.costmap = costmap or build_costmap(world, robot_radius, speed_model, speed_cfg)
        """The costmap, built once per map and kept across queries (one costmap may serve several planners)."""
        self.resolution = self.costmap.grid.resolution
        """Cell size of the planning grid in metres."""
        self.build_s = round(self.costmap.build_s, 4)
        """Seconds the costmap took to build (not in any planning time; of the build it shares, when given one)."""
        log.info("gridastar costmap of %s: %s cells of %g m in %.3f s", world.name, self.costmap.cost.shape,
                 self.resolution, self.build_s)

    def _solve(self, ptc) -> ob.PlannerStatus:
        invalid, start, goal = self.checked_query()
        if invalid is not None:
            return invalid
        if ptc():
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        t0 = time.perf_counter()
        path = self.costmap.search(start, goal)
        log.debug("gridastar: %s in %.4f s", "no path" if path is None else f"{len(path)} waypoints",
                  time.perf_counter() - t0)
        if path is None:  # the search ended without reaching the goal's cell: no path on this costmap
            return ob.PlannerStatus(ob.PlannerStatus.INFEASIBLE)
        ompl_path = array_to_path(self._si, path)
        pdef = self.getProblemDefinition()
        if self.path_is_valid(path):
            pdef.addSolutionPath(ompl_path)
            return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)
        pdef.addSolutionPath(ompl_path, True, float(np.linalg.norm(path[-1] - goal)), self.getName())
        return ob.PlannerStatus(ob.PlannerStatus.APPROXIMATE_SOLUTION)
