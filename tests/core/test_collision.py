"""The shared FCL model: rectangle merging, wall/free points on small_house, border walls."""

from __future__ import annotations

import numpy as np
import pytest

from fbnt_ompl.core.collision import CollisionModel, merge_rectangles
from fbnt_ompl.core.world import GridWorld


def paint(rects: np.ndarray, shape) -> np.ndarray:
    """How many rectangles cover each cell."""
    count = np.zeros(shape, int)
    for ix0, iy0, ix1, iy1 in rects:
        count[ix0:ix1, iy0:iy1] += 1
    return count


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("density", [0.1, 0.5, 0.9])
def test_merge_rectangles_exact_disjoint_cover(seed, density):
    rng = np.random.default_rng(seed)
    shape = tuple(rng.integers(1, 25, size=2))
    occ = rng.random(shape) < density
    rects = merge_rectangles(occ)
    assert rects.ndim == 2 and rects.shape[1] == 4
    assert np.all(rects[:, 2] > rects[:, 0]) and np.all(rects[:, 3] > rects[:, 1])  # non-empty, exclusive ends
    assert np.all(rects[:, :2] >= 0) and np.all(rects[:, 2] <= shape[0]) and np.all(rects[:, 3] <= shape[1])
    np.testing.assert_array_equal(paint(rects, shape), occ.astype(int))  # each True cell exactly once, no False cell


def test_merge_rectangles_edge_cases():
    assert merge_rectangles(np.zeros((5, 4), bool)).shape == (0, 4)
    np.testing.assert_array_equal(merge_rectangles(np.ones((5, 4), bool)), [[0, 0, 5, 4]])
    occ = np.zeros((6, 5), bool)
    occ[1:3, 1:4] = True  # one block
    occ[4, :] = True  # one full column
    rects = sorted(map(tuple, merge_rectangles(occ).tolist()))
    assert rects == [(1, 1, 3, 4), (4, 0, 5, 5)]


def test_small_house_merges_into_few_primitives(small_house):
    cm = CollisionModel(small_house, 0.2)
    n_cells = int(small_house.occupied.sum())
    assert cm.n_primitives < n_cells / 100
    assert cm.n_primitives == len(merge_rectangles(small_house.occupied)) + 4  # + border walls


def test_small_house_wall_and_free_point(small_house, cell_centre, deep_wall_cell, open_free_cell):
    cm = CollisionModel(small_house, 0.2)
    wall = cell_centre(small_house, deep_wall_cell(small_house, 0.1))
    free = cell_centre(small_house, open_free_cell(small_house, 0.5))
    assert cm.in_collision(wall)
    assert cm.clearance(wall) <= 0
    assert not cm.in_collision(free)
    # a 0.2 m disc at a centre more than 0.5 m from every wall has at least ~0.3 m to spare
    assert cm.clearance(free) > 0.5 - 0.2 - small_house.resolution


def test_robot_radius_matters(box_world):
    w = box_world(resolution=0.1, origin=(0.0, 0.0))  # wall face at x = 1.8 for y < 2
    q = np.array([1.5, 1.0])  # 0.3 m from the wall
    assert not CollisionModel(w, 0.25).in_collision(q)
    assert CollisionModel(w, 0.35).in_collision(q)
    assert CollisionModel(w, 0.25).clearance(q) == pytest.approx(0.05, abs=1e-6)


@pytest.mark.parametrize("radius", [0.0, -0.1])
def test_rejects_non_positive_radius(radius, box_world):
    with pytest.raises(ValueError, match="radius"):
        CollisionModel(box_world(), radius)


def test_border_walls_keep_robot_inside():
    w = GridWorld(np.zeros((20, 10), bool), 0.1, np.array([-1.0, -0.5]))  # an empty 2 x 1 m box
    cm = CollisionModel(w, 0.2)
    assert cm.n_primitives == 4
    assert not cm.in_collision(np.array([0.0, 0.0]))
    assert cm.clearance(np.array([0.0, 0.0])) == pytest.approx(0.3, abs=1e-6)  # 0.5 m to top/bottom minus radius
    for q in ([-0.85, 0.0], [0.85, 0.0], [0.0, -0.35], [0.0, 0.35], [-1.0, -0.5], [1.05, 0.0], [0.0, -1.2]):
        assert cm.in_collision(np.array(q)), q
    # the walls are 1 m slabs: points far outside are caught by the bounds checks of the validity
    # checker and the validator, not by FCL
    assert not cm.in_collision(np.array([0.75, 0.25]))  # just fits in the corner region


def test_3d_voxel_world():
    occ = np.zeros((10, 10, 10), bool)
    occ[5, :, :] = True
    w = GridWorld(occ, 0.1, np.zeros(3))
    cm = CollisionModel(w, 0.1)
    assert cm.in_collision(np.array([0.55, 0.5, 0.5]))
    assert not cm.in_collision(np.array([0.25, 0.5, 0.5]))
    assert cm.in_collision(np.array([0.25, 0.5, 0.95]))  # touches the top border wall
