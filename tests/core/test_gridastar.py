"""Grid A* on the planning grid: the octile bound on a known optimum, corners not cut, 3D, and the size limit."""

from __future__ import annotations

import math

import numpy as np
import pytest

import fbnt_ompl.core.gridastar as gridastar
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.gridastar import CostMap
from fbnt_ompl.core.validate import Validator
from fbnt_ompl.core.world import GridWorld
from fbnt_ompl.evaluate.quality import path_time
from fbnt_ompl.field.config import SpeedConfig
from fbnt_ompl.field.speed import target_speed

R = 0.2
OCTILE = math.sqrt(4 - 2 * math.sqrt(2))
"""Largest ratio of an 8-connected grid path's length to the straight line's (at 22.5 degrees): 1.0824."""


def _open_room() -> GridWorld:
    occ = np.zeros((120, 120), bool)  # 6 x 6 m, walls at the border only
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    return GridWorld(occ, 0.05, np.zeros(2), name="open6")


@pytest.mark.parametrize("angle", [0.0, 22.5, 30.0, 45.0, 67.5])
def test_travel_time_is_within_the_octile_bound_of_the_known_optimum(angle):
    """Far from the walls S* is the free-space speed 1 m/s, so the optimum is the straight line's length in
    seconds; A*'s path takes at least that and at most the octile factor more (plus its two end joins)."""
    world, speed = _open_room(), SpeedConfig()
    cm = CostMap.build(world, R, lambda sd: target_speed(sd, R, speed))
    a = np.array([3.0, 3.0]) - 1.6 * np.array([math.cos(math.radians(angle)), math.sin(math.radians(angle))])
    b = np.array([3.0, 3.0]) + 1.6 * np.array([math.cos(math.radians(angle)), math.sin(math.radians(angle))])
    path = cm.search(a, b)
    assert path is not None and np.allclose(path[0], a) and np.allclose(path[-1], b)
    optimum = float(np.linalg.norm(b - a))  # seconds at 1 m/s
    t = path_time(world, R, speed, path)
    join = 2 * math.sqrt(2) * cm.grid.resolution  # start and goal joined to their cells' centres
    assert optimum - 1e-9 <= t <= OCTILE * optimum + join, (t, optimum)
    assert Validator(world, R)(path, a, b).valid


def test_the_cost_is_the_travel_time_or_the_length():
    """Unit cost gives the shortest grid path; the TSDF cost keeps it out of the slow band along a wall."""
    occ = np.zeros((80, 60), bool)
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    occ[38:42, :40] = True  # a wall from the lower border, leaving a 1 m gap at the top
    world = GridWorld(occ, 0.05, np.zeros(2), name="wall")
    a, b = np.array([1.0, 0.5]), np.array([3.0, 0.5])
    speed = SpeedConfig()
    unit = CostMap.build(world, R, None, "unit").search(a, b)
    tsdf = CostMap.build(world, R, lambda sd: target_speed(sd, R, speed)).search(a, b)
    v = Validator(world, R)
    assert v(unit, a, b).valid and v(tsdf, a, b).valid
    length = lambda p: float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())  # noqa: E731
    assert length(unit) < length(tsdf)
    assert path_time(world, R, speed, tsdf) < path_time(world, R, speed, unit)
    assert v(tsdf, a, b).min_clearance > v(unit, a, b).min_clearance


def test_a_diagonal_move_does_not_cut_past_a_blocked_cell():
    grid = GridWorld(np.zeros((3, 3), bool), 1.0, np.zeros(2), name="corner")
    free = np.ones((3, 3), bool)
    free[1, 0] = free[0, 1] = False  # cell (0, 0) leads out only diagonally, past two blocked cells
    a, b = np.array([0.5, 0.5]), np.array([2.5, 2.5])
    assert CostMap.from_costs(grid, np.ones((3, 3)), free).search(a, b) is None
    free[1, 0] = True
    path = CostMap.from_costs(grid, np.ones((3, 3)), free).search(a, b)
    assert path is not None and path.tolist()[:2] == [[0.5, 0.5], [1.5, 0.5]]  # the way round the corner


def test_unreachable_goal_gives_no_path():
    occ = np.zeros((60, 40), bool)
    occ[28:32, :] = True  # a wall across the room
    world = GridWorld(occ, 0.05, np.zeros(2), name="split")
    cm = CostMap.build(world, R, None, "unit")
    assert cm.search(np.array([0.5, 1.0]), np.array([2.5, 1.0])) is None


def test_3d_grid_with_a_wall_and_a_window():
    occ = np.zeros((30, 30, 30), bool)
    occ[14:16, :, :] = True
    occ[14:16, 12:18, 12:18] = False  # a window in the middle of the wall
    world = GridWorld(occ, 0.1, np.zeros(3), name="box3d")
    cm = CostMap.build(world, R, None, "unit")
    a, b = np.array([0.5, 1.5, 1.5]), np.array([2.5, 1.5, 1.5])
    path = cm.search(a, b)
    assert path is not None and path.shape[1] == 3
    assert Validator(world, R)(path, a, b).valid
    assert np.linalg.norm(np.diff(path, axis=0), axis=1).sum() < OCTILE * 1.1 * 2.0 + 0.2


def test_a_grid_over_the_limit_is_refused_in_one_line(monkeypatch):
    monkeypatch.setattr(gridastar, "MAX_CELLS", 1000)
    with pytest.raises(InputError, match=r"gridastar: the planning grid of open6 has 14,400 cells of 0.05 m .* use fmm"):
        CostMap.build(_open_room(), R)
