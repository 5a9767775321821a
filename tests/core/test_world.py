"""GridWorld: metric frame, cell lookup, signed distance (vs. the FCL model), fingerprint, refinement."""

from __future__ import annotations

import numpy as np
import pytest

from fbnt_ompl.core.collision import CollisionModel
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.world import GridWorld


def test_bounds_extent_free_area(box_world):
    w = box_world(nx=40, ny=30, resolution=0.1, origin=(-1.0, 2.0))
    assert w.dim == 2
    np.testing.assert_allclose(w.lo, [-1.0, 2.0])
    np.testing.assert_allclose(w.hi, [3.0, 5.0])
    np.testing.assert_allclose(w.extent, [4.0, 3.0])
    assert w.free_area == pytest.approx((40 * 30 - 4 * 20) * 0.01)
    with pytest.raises(ValueError):
        w.lo[0] = 99.0  # lo is a read-only copy, never a view of the origin
    assert w.origin[0] == -1.0


def test_3d_free_volume():
    occ = np.zeros((4, 5, 6), bool)
    occ[0] = True
    w = GridWorld(occ, 0.5, np.zeros(3))
    assert w.dim == 3
    np.testing.assert_allclose(w.extent, [2.0, 2.5, 3.0])
    assert w.free_area == pytest.approx(3 * 5 * 6 * 0.125)


@pytest.mark.parametrize("kwargs, match", [
    (dict(occupied=np.zeros(5, bool), resolution=1.0, origin=[0.0]), "2D or 3D"),
    (dict(occupied=np.zeros((3, 3), bool), resolution=1.0, origin=[0.0, 0.0, 0.0]), "origin"),
    (dict(occupied=np.zeros((3, 3), bool), resolution=0.0, origin=[0.0, 0.0]), "resolution"),
])
def test_rejects_bad_construction(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GridWorld(**kwargs)


G = np.zeros((4, 3), bool)


@pytest.mark.parametrize("kwargs, match", [
    (dict(occupied=np.zeros((0, 3), bool), resolution=1.0, origin=[0.0, 0.0]), "empty grid"),
    (dict(occupied=G, resolution=float("inf"), origin=[0.0, 0.0]), "resolution inf"),
    (dict(occupied=G, resolution=float("nan"), origin=[0.0, 0.0]), "resolution nan"),
    (dict(occupied=G, resolution=1e300, origin=[0.0, 0.0]), "resolution 1e.300"),
    (dict(occupied=G, resolution=1e-9, origin=[0.0, 0.0]), "resolution 1e-09"),
    (dict(occupied=G, resolution=-0.5, origin=[0.0, 0.0]), "resolution -0.5"),
    (dict(occupied=G, resolution=0.5, origin=[float("nan"), 0.0]), "origin .nan"),
    (dict(occupied=G, resolution=0.5, origin=[0.0, float("-inf")]), "origin .0.0, -inf"),
    (dict(occupied=G, resolution=0.5, origin=[1e308, 0.0]), "origin .1e.308"),
    (dict(occupied=G, resolution=0.5, origin=[0.0, -2e6]), "origin"),
    (dict(occupied=G, resolution=0.5, origin=[999999.0, 0.0]), "reaches"),  # 4 cells of 0.5 m: 1,000,001 m
    (dict(occupied=G, resolution=1000.0, origin=[-1e6 + 1.0, 0.0]), None),  # in range: accepted
])
def test_rejects_non_finite_and_out_of_range(kwargs, match):
    """Every loader's world passes here, so inf/NaN/overflowing frames never reach FCL."""
    if match is None:
        w = GridWorld(**kwargs, source="ok.yaml")
        assert np.all(np.isfinite(w.hi))
        return
    with pytest.raises(InputError, match=match) as exc:
        GridWorld(**kwargs, source="m.yaml")
    assert str(exc.value).startswith("m.yaml: ") and "\n" not in str(exc.value)
    with pytest.raises(InputError, match="^box: "):  # without a source, the message names the map
        GridWorld(**kwargs, name="box")


def test_to_cell_and_in_bounds(box_world):
    w = box_world(resolution=0.1, origin=(-1.0, 2.0))
    pts = np.array([[-1.0, 2.0], [-0.95, 2.05], [-0.9001, 2.0999], [-0.899, 2.101], [2.999, 4.999], [-1.01, 2.0]])
    np.testing.assert_array_equal(w.to_cell(pts), [[0, 0], [0, 0], [0, 0], [1, 1], [39, 29], [-1, 0]])
    np.testing.assert_array_equal(w.in_bounds(pts), [True, True, True, True, True, False])
    # the upper bound itself counts as inside; just past it does not
    np.testing.assert_array_equal(w.in_bounds(np.array([[3.0, 5.0], [3.0001, 4.0], [0.0, 5.0001]])), [True, False, False])
    assert w.in_bounds(np.array([0.0, 3.0])).shape == (1,)  # a single point is accepted


def test_is_occupied_cell(box_world, cell_centre):
    w = box_world(resolution=0.1, origin=(-1.0, 2.0))
    wall = cell_centre(w, (19, 5))
    free = cell_centre(w, (5, 5))
    above_wall = cell_centre(w, (19, 25))
    outside = np.array([10.0, 10.0])
    np.testing.assert_array_equal(w.is_occupied_cell(np.array([wall, free, above_wall, outside])), [True, False, False, True])


def test_cell_centres(box_world):
    w = box_world(nx=4, ny=3, resolution=0.5, origin=(1.0, -1.0))
    c = w.cell_centres()
    assert c.shape == (4, 3, 2)
    np.testing.assert_allclose(c[0, 0], [1.25, -0.75])
    np.testing.assert_allclose(c[3, 2], [2.75, 0.25])
    np.testing.assert_array_equal(w.to_cell(c.reshape(-1, 2)).reshape(4, 3, 2)[2, 1], [2, 1])


def test_signed_distance_grid_synthetic(box_world):
    """On a synthetic wall: values at cell centres to the boundary of the nearest non-free cell (border included)."""
    w = box_world(nx=40, ny=30, resolution=0.1, origin=(0.0, 0.0))
    sd = w.signed_distance_grid
    assert sd.shape == w.occupied.shape
    assert np.all(sd[w.occupied] < 0) and np.all(sd[~w.occupied] > 0)
    # cell (10, 29) sits at the top border: half a cell from the outside
    assert sd[10, 29] == pytest.approx(0.05)
    # cell (10, 15): nearest obstacle is the wall face at x = 1.8 (centre at x = 1.05) -> 0.75 m
    assert sd[10, 15] == pytest.approx(0.75)
    # inside the 4-cell-thick wall (x in [1.8, 2.2]): centre x = 1.95 is 0.15 m from the wall's face
    assert sd[19, 5] == pytest.approx(-0.15)
    assert sd[18, 5] == pytest.approx(-0.05)


def test_distance_signs_and_interpolation(small_house, cell_centre, deep_wall_cell, open_free_cell):
    sd = small_house.signed_distance_grid
    wall = cell_centre(small_house, deep_wall_cell(small_house, 0.1))
    free = cell_centre(small_house, open_free_cell(small_house, 0.5))
    d = small_house.distance(np.array([wall, free]))
    assert d[0] < -0.1 + 1e-9 and d[1] > 0.5 - 1e-9
    # at cell centres the interpolation returns the grid value itself
    idx = np.argwhere(np.isfinite(sd))[::9973]
    np.testing.assert_allclose(small_house.distance(cell_centre(small_house, idx)), sd[tuple(idx.T)], atol=1e-9)
    # signs follow the grid: every free centre positive, every occupied centre negative
    assert np.all(small_house.distance(cell_centre(small_house, idx))[~small_house.occupied[tuple(idx.T)]] > 0)
    assert np.all(small_house.distance(cell_centre(small_house, idx))[small_house.occupied[tuple(idx.T)]] < 0)


def test_distance_outside_the_map_is_negative(box_world):
    w = box_world(resolution=0.1, origin=(0.0, 0.0))
    d_in = w.distance(np.array([[1.0, 2.95]]))[0]
    d_out = w.distance(np.array([[1.0, 3.95]]))[0]  # 0.95 m above the top border (y = 3)
    assert d_in == pytest.approx(0.05)
    assert d_out < 0
    assert d_out == pytest.approx(d_in - 0.95)


@pytest.mark.parametrize("radius", [0.05, 0.2])
def test_distance_agrees_with_fcl_clearance(small_house, radius):
    """world.distance minus the radius matches the FCL clearance within one cell at random free points."""
    rng = np.random.default_rng(1234)
    cm = CollisionModel(small_house, radius)
    pts = rng.uniform(small_house.lo, small_house.hi, size=(4000, 2))
    d = small_house.distance(pts)
    near_free = pts[d > 0]  # most random points are in unknown space; keep those in the house
    assert len(near_free) > 300
    hits = np.array([cm.in_collision(p) for p in near_free])
    free_pts = near_free[~hits]
    assert len(free_pts) > 100
    clear = np.array([cm.clearance(p) for p in free_pts])
    err = (small_house.distance(free_pts) - radius) - clear
    assert np.abs(err).max() <= small_house.resolution
    # and the sign agrees: colliding points are not more than a cell clear by the distance field
    assert np.all(small_house.distance(near_free[hits]) <= radius + small_house.resolution)


def test_fingerprint_changes(box_world):
    w = box_world()
    fp = w.fingerprint()
    assert fp == box_world().fingerprint()  # same content, same fingerprint
    assert len(fp) == 64
    occ = w.occupied.copy()
    occ[0, 0] = True
    assert GridWorld(occ, w.resolution, w.origin).fingerprint() != fp
    assert GridWorld(w.occupied, w.resolution * 1.5, w.origin).fingerprint() != fp
    assert GridWorld(w.occupied, w.resolution, w.origin + [0.1, 0.0]).fingerprint() != fp
    # same cells in another shape
    assert GridWorld(w.occupied.reshape(30, 40), w.resolution, w.origin).fingerprint() != fp
    # name and source are not part of it
    assert GridWorld(w.occupied, w.resolution, w.origin, name="other", source="x").fingerprint() == fp


def test_refined(box_world):
    w = box_world(nx=40, ny=30, resolution=0.1, origin=(-1.0, 2.0))
    assert w.refined(1) is w
    r = w.refined(3)
    assert r.occupied.shape == (120, 90)
    assert r.resolution == pytest.approx(w.resolution / 3)
    np.testing.assert_allclose(r.lo, w.lo)
    np.testing.assert_allclose(r.hi, w.hi)
    assert r.free_area == pytest.approx(w.free_area)
    # every fine cell has its coarse parent's occupancy
    fine = r.cell_centres().reshape(-1, 2)
    np.testing.assert_array_equal(w.is_occupied_cell(fine), r.occupied.reshape(-1))
    assert r.name == w.name and r.meta == w.meta and r.meta is not w.meta


@pytest.mark.parametrize("resolution, radius, factor", [(0.05, 0.2, 1), (0.1, 0.2, 1), (0.1, 0.15, 2), (1.0, 0.3, 7), (1.0, 0.5, 4)])
def test_planning_grid(resolution, radius, factor, box_world):
    w = box_world(nx=8, ny=6, resolution=resolution)
    g = w.planning_grid(radius)
    assert g.occupied.shape == (8 * factor, 6 * factor)
    assert g.resolution <= 0.5 * radius + 1e-12
    assert g.resolution == pytest.approx(resolution / factor)
    if factor == 1:
        assert g is w


def test_components_split_by_wall():
    occ = np.zeros((40, 30), bool)
    occ[18:22, :] = True  # a wall from border to border
    w = GridWorld(occ, 0.1, np.zeros(2))
    labels = w.components(0.1)
    assert labels.shape == occ.shape
    assert labels[5, 15] > 0 and labels[35, 15] > 0 and labels[5, 15] != labels[35, 15]
    assert np.all(labels[w.signed_distance_grid < 0.15] == 0)  # robot_free_mask: radius + half a cell
    assert len(np.unique(labels[labels > 0])) == 2
