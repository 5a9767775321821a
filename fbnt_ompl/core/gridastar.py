"""A* on the planning grid: the grid search a ROS / Nav2 user compares a learned planner with.

The search is libtcod's compiled A* (python-tcod's ``tcod.path``), chosen over scikit-image's ``MCP_Geometric``
by measured speed (``benchmarks/grid_astar.py``, 20 seeded queries per map, the same costmap): a median 4.7 / 10.1 /
38.4 ms on small_house / willow_garage / building_31 against MCP's 13.6 / 18.0 / 101.0 ms (MCP is Dijkstra, without
a heuristic), with paths of the same cost. On the 2.5 M-cell grid of atkinson_1f it took 38.4 ms against MCP's 26.2:
there a search spends about 40 ms (on a loaded machine) setting up its per-cell arrays (benchmarks/README.md,
"Baselines").

The costmap is built once per map (:meth:`CostMap.build`): the cells of the planning grid
(:meth:`~fbnt_ompl.core.world.GridWorld.planning_grid`, as the FMM baseline's) where the robot fits, each costing
``1 / S*`` seconds per metre under the TSDF speed S* (paper eq. 7), or 1 for path length. Moves go to all
``3^d - 1`` neighbours (8-connected in 2D, 26 in 3D), a move costing its length times the cost of the cell it
enters; a diagonal move is allowed only where the cells it cuts past are free too. Costs are integers
(:data:`COST_UNITS` per second per metre, :data:`STEP_UNITS` per cell step), A*'s heuristic is the octile distance
at the cheapest cell's cost, which never over-estimates. Paths run through cell centres, from the start point to the
goal point, with runs of equal moves merged.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.geodesic import planning_problem
from fbnt_ompl.core.world import GridWorld

COST_UNITS = 100
"""Integer cost units per second per metre of a cell (``1 / S*`` rounded to 1 %; at least 1)."""
STEP_UNITS = {1: 70, 2: 99, 3: 121}
"""Integer length of a move by the number of axes it changes: 1, sqrt(2), sqrt(3) cells, to 0.2 %."""
MAX_CELLS = 60_000_000
"""Largest planning grid A* takes: 60 M cells, about 3 GB for a 3D costmap (26 move rules of a byte per cell)
and the search's distance and traversal arrays (:data:`BYTES_PER_CELL`)."""
BYTES_PER_CELL = {2: 4 + 8 + 4 + 8, 3: 4 + 26 + 4 + 12}
"""Memory of the costmap and one search per planning-grid cell, in bytes: the cost (int32), one condition byte per
move rule, the distance (int32) and the traversal (int32 per axis)."""


@dataclass
class CostMap:
    """The grid A* searches, built once per map and robot (:meth:`build`), then queried (:meth:`search`)."""

    grid: GridWorld
    """The planning grid (cells at most half the robot radius)."""
    cost: np.ndarray
    """``[*shape]`` int32: cost units of entering each cell (0 where the robot does not fit)."""
    graph: object
    """The ``tcod.path.CustomGraph`` of the moves."""
    speed_model: str
    """``"tsdf"`` (cost 1 / S*, the travel-time objective) or ``"unit"`` (cost 1, path length)."""
    build_s: float
    """Seconds the build took (planning grid, speed, moves)."""

    @classmethod
    def build(cls, world: GridWorld, robot_radius: float, speed: Optional[Callable[[np.ndarray], np.ndarray]] = None,
              speed_model: str = "tsdf") -> "CostMap":
        """The costmap of a robot of ``robot_radius`` metres in ``world``: ``speed`` maps the planning grid's signed
        distance (metres) to m/s (None: unit speed, costs are lengths). InputError when the grid is larger than
        :data:`MAX_CELLS`."""
        t0 = time.perf_counter()
        grid = world.planning_grid(robot_radius)
        cells = int(np.prod(grid.occupied.shape))
        if cells > MAX_CELLS:
            mb = cells * BYTES_PER_CELL[grid.dim] / 1e6
            raise InputError(f"gridastar: the planning grid of {world.name} has {cells:,} cells of "
                             f"{grid.resolution:g} m (about {mb:,.0f} MB for A*), more than its limit of "
                             f"{MAX_CELLS:,}; use fmm, or a larger robot radius (coarser grid)")
        grid, s, blocked = planning_problem(world, robot_radius, speed)
        free = ~blocked  # [*shape]
        out = cls.from_costs(grid, np.where(free, 1.0 / np.maximum(s, 1e-12), 0.0), free, speed_model)
        out.build_s = time.perf_counter() - t0
        return out

    @classmethod
    def from_costs(cls, grid: GridWorld, seconds_per_metre: np.ndarray, free: np.ndarray,
                   speed_model: str = "tsdf") -> "CostMap":
        """The costmap of ``grid`` whose ``free [*shape]`` cells cost ``seconds_per_metre [*shape]`` (any positive
        number; metres per metre for length): the moves and A*'s heuristic of :meth:`build`."""
        import tcod.path

        t0 = time.perf_counter()
        free = np.asarray(free, bool)
        cost = np.where(free, np.maximum(np.rint(COST_UNITS * seconds_per_metre), 1), 0).astype(np.int32)
        graph = tcod.path.CustomGraph(cost.shape)
        d = grid.dim
        for move in itertools.product((-1, 0, 1), repeat=d):
            axes = [k for k in range(d) if move[k]]
            if not axes:
                continue
            allowed = free.copy()  # a move may start where the cells it cuts past are free
            for n in range(1, len(axes)):
                for sub in itertools.combinations(axes, n):
                    part = tuple(move[k] if k in sub else 0 for k in range(d))
                    allowed &= _shifted(free, part)
            graph.add_edge(move, STEP_UNITS[len(axes)], cost=cost, condition=allowed.view(np.int8))
        cheapest = int(cost[free].min()) if free.any() else 1
        graph.set_heuristic(cardinal=STEP_UNITS[1] * cheapest, diagonal=STEP_UNITS[2] * cheapest,
                            z=(STEP_UNITS[3] - STEP_UNITS[2]) * cheapest if d == 3 else 0)
        return cls(grid, cost, graph, speed_model, time.perf_counter() - t0)

    def cell(self, point: np.ndarray) -> Optional[tuple[int, ...]]:
        """The free cell of ``point [d]`` (metres): its own, else the nearest free cell centre among its neighbours
        (a point near a wall can lie in a cell whose centre is too close); None when there is none."""
        idx = self.grid.to_cell(np.asarray(point, float)[None])[0]
        shape = np.array(self.cost.shape)
        best, best_d = None, math.inf
        for off in itertools.product((0, -1, 1), repeat=self.grid.dim):
            c = idx + np.array(off)
            if np.any(c < 0) or np.any(c >= shape) or self.cost[tuple(c)] <= 0:
                continue
            dist = float(np.linalg.norm(self.grid.origin + (c + 0.5) * self.grid.resolution - point))
            if dist < best_d:
                best, best_d = tuple(int(v) for v in c), dist
            if not any(off):
                break
        return best

    def search(self, start: np.ndarray, goal: np.ndarray) -> Optional[np.ndarray]:
        """The A* path ``[n, d]`` in metres from ``start`` to ``goal``: the two points joined through the centres of
        the cells A* visits, runs of equal moves merged; None when either has no free cell or no path joins them."""
        import tcod.path

        a, b = self.cell(start), self.cell(goal)
        if a is None or b is None:
            return None
        finder = tcod.path.Pathfinder(self.graph)
        finder.add_root(a)
        cells = finder.path_to(b)  # [m, d] int, a to b inclusive; [[b]] alone when b is not reached
        if tuple(cells[0]) != a:
            return None
        keep = np.ones(len(cells), bool)  # drop the cells inside a straight run
        if len(cells) > 2:
            step = np.diff(cells, axis=0)
            keep[1:-1] = np.any(step[1:] != step[:-1], axis=1)
        centres = self.grid.origin + (cells[keep] + 0.5) * self.grid.resolution  # [k, d]
        path = np.vstack([np.asarray(start, float), centres, np.asarray(goal, float)])  # [k + 2, d]
        apart = np.any(np.diff(path, axis=0) != 0, axis=1)  # an end point on its cell's centre is not repeated
        return path[np.concatenate([[True], apart])] if len(path) > 2 else path


def _shifted(mask: np.ndarray, offset: tuple[int, ...]) -> np.ndarray:
    """``out[n] = mask[n + offset]`` (False outside the grid)."""
    out = np.zeros_like(mask)
    src = tuple(slice(max(o, 0), n + min(o, 0)) for o, n in zip(offset, mask.shape))
    dst = tuple(slice(max(-o, 0), n + min(-o, 0)) for o, n in zip(offset, mask.shape))
    out[dst] = mask[src]
    return out
