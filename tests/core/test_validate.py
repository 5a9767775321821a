"""The one path validator: collisions, endpoints, bounds, planner paths; densify, length and turning."""

from __future__ import annotations

import numpy as np
import pytest

from fbnt_ompl.ompl.session import PlanSession
from fbnt_ompl.core.queries import sample_queries
from fbnt_ompl.core.paths import densify, path_length, turning_angle
from fbnt_ompl.core.validate import Validator


@pytest.fixture(scope="module")
def house_validator(small_house):
    return Validator(small_house, 0.2)


def test_straight_path_through_wall_is_rejected(small_house, house_validator, segment_through_wall):
    a, b, wall = segment_through_wall(small_house)
    assert not house_validator.collision.in_collision(a) and not house_validator.collision.in_collision(b)
    v = house_validator(np.array([a, b]), a, b)
    assert not v.valid
    assert "collid" in v.reason
    assert v.min_clearance == 0.0
    assert v.length == pytest.approx(np.linalg.norm(b - a))
    # the endpoints alone are fine: a one-point "path" at a is valid
    assert house_validator(np.array([a]), a, a).valid


def test_wrong_endpoints_are_rejected(box_world):
    w = box_world(resolution=0.1, origin=(0.0, 0.0))  # wall x in [1.8, 2.2], y < 2
    val = Validator(w, 0.2)
    path = np.array([[0.5, 1.0], [0.5, 2.6], [3.5, 2.6], [3.5, 1.0]])
    assert val(path, path[0], path[-1]).valid
    v = val(path, path[0] + [0.3, 0.0], path[-1])
    assert not v.valid and "start" in v.reason
    v = val(path, path[0], path[-1] + [0.0, 0.3])
    assert not v.valid and "goal" in v.reason
    # within the tolerance (one cell) is still fine
    assert val(path, path[0] + [0.05, 0.0], path[-1] - [0.0, 0.09]).valid
    assert val.tolerance == pytest.approx(0.1)


def test_out_of_bounds_is_rejected(box_world):
    w = box_world(resolution=0.1, origin=(0.0, 0.0))
    val = Validator(w, 0.2)
    path = np.array([[0.5, 1.0], [0.5, 3.5], [1.0, 1.0]])
    v = val(path)
    assert not v.valid and "outside the map" in v.reason and "waypoint 1" in v.reason


@pytest.mark.parametrize("path, match", [
    (np.zeros((0, 2)), "shape"),
    (np.zeros((3, 3)), "shape"),
    (None, "shape"),
    (np.array([[0.5, 1.0], [np.nan, 1.0]]), "non-finite"),
])
def test_malformed_paths(path, match, box_world):
    v = Validator(box_world(resolution=0.1, origin=(0.0, 0.0)), 0.2)(path)
    assert not v.valid and match in v.reason


def test_path_touching_the_wall_is_rejected(box_world):
    w = box_world(resolution=0.1, origin=(0.0, 0.0))
    val = Validator(w, 0.2)
    # passes over the wall top (y = 2) with only 0.15 m to spare for a 0.2 m robot
    v = val(np.array([[0.5, 2.15], [3.5, 2.15]]))
    assert not v.valid and "collid" in v.reason
    ok = val(np.array([[0.5, 2.5], [3.5, 2.5]]))
    assert ok.valid and ok.min_clearance == pytest.approx(0.3, abs=1e-6)
    assert ok.reason == "" and ok.n_waypoints == 2 and ok.turning == pytest.approx(0.0, abs=1e-6)
    d = ok.to_dict()
    assert set(d) == {"valid", "reason", "length", "min_clearance", "n_waypoints", "turning"}


def test_accepts_planner_paths(small_house, house_validator):
    queries = sample_queries(small_house, 0.2, 4, seed=11)
    session = PlanSession(small_house, 0.2, "rrtconnect", seed=11)
    for q in queries:
        rec = session.solve(q[:2], q[2:], 5.0)
        assert rec["status"] == "exact"
        v = house_validator(np.array(rec["path"]), q[:2], q[2:])
        assert v.valid, v.reason
        assert v.min_clearance > 0 and v.length >= np.linalg.norm(q[2:] - q[:2]) - 1e-6


@pytest.mark.parametrize("step", [0.05, 0.3, 1.0, 10.0])
def test_densify(step):
    rng = np.random.default_rng(5)
    path = np.cumsum(rng.normal(size=(6, 2)), axis=0)
    dense = densify(path, step)
    np.testing.assert_array_equal(dense[0], path[0])
    np.testing.assert_array_equal(dense[-1], path[-1])
    assert np.all(np.linalg.norm(np.diff(dense, axis=0), axis=1) <= step + 1e-12)
    assert path_length(dense) == pytest.approx(path_length(path))  # the points lie on the polyline, in order
    # every original waypoint is kept
    for p in path:
        assert np.min(np.linalg.norm(dense - p, axis=1)) < 1e-12


def test_densify_short_and_degenerate():
    one = np.array([[1.0, 2.0]])
    np.testing.assert_array_equal(densify(one, 0.1), one)
    dup = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    dense = densify(dup, 0.25)
    assert len(dense) == 1 + 1 + 4
    np.testing.assert_allclose(dense[-1], [1.0, 0.0])


def test_length_and_turning_known_polyline(box_world):
    path = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0], [3.0, 4.0], [0.0, 0.0]])  # 3-4-5 triangle, one repeated point
    assert path_length(path) == pytest.approx(12.0)
    # turns: 90 deg at (3, 0), then from +y to (-3, -4)/5 at (3, 4): arccos(-0.8); the zero-length segment is ignored
    assert turning_angle(path) == pytest.approx(np.pi / 2 + np.arccos(-0.8))
    assert turning_angle(np.array([[0, 0], [1, 1], [2, 2], [5, 5]])) == pytest.approx(0.0, abs=1e-6)
    assert turning_angle(np.array([[0, 0], [1, 0], [0, 0]])) == pytest.approx(np.pi)
    assert path_length(np.array([[1.0, 1.0]])) == 0.0 and turning_angle(np.array([[1.0, 1.0]])) == 0.0
    v = Validator(box_world(resolution=0.1, origin=(0.0, 0.0)), 0.2)(np.array([[0.5, 0.5], [1.0, 0.5], [1.0, 1.2]]))
    assert v.valid and v.length == pytest.approx(1.2) and v.turning == pytest.approx(np.pi / 2)
