"""Seeded start/goal queries: determinism, feasibility, separation, JSON and .scen I/O."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fbnt_ompl.core.collision import CollisionModel
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.maps.movingai import load_scenarios
from fbnt_ompl.core.queries import load_queries, sample_free_points, sample_queries, save_queries
from fbnt_ompl.core.world import GridWorld

R = 0.2


@pytest.fixture(scope="module")
def house_cm(small_house):
    return CollisionModel(small_house, R)


def test_seeded_determinism(small_house, house_cm):
    a = sample_queries(small_house, R, 15, seed=3, collision=house_cm)
    b = sample_queries(small_house, R, 15, seed=3)
    c = sample_queries(small_house, R, 15, seed=4, collision=house_cm)
    assert a.shape == (15, 4)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_queries_are_feasible(small_house, house_cm):
    q = sample_queries(small_house, R, 40, seed=5, collision=house_cm)
    grid = small_house.planning_grid(R)
    labels = grid.components(R)
    starts, goals = q[:, :2], q[:, 2:]
    assert np.all(small_house.in_bounds(starts)) and np.all(small_house.in_bounds(goals))
    assert not any(house_cm.in_collision(p) for p in np.vstack([starts, goals]))
    ls = labels[tuple(grid.to_cell(starts).T)]
    lg = labels[tuple(grid.to_cell(goals).T)]
    assert np.all(ls > 0) and np.all(ls == lg)
    default_sep = 0.1 * np.linalg.norm(small_house.extent)
    assert np.all(np.linalg.norm(goals - starts, axis=1) >= default_sep)


def test_min_separation_and_components():
    """Two rooms split by a full wall: every pair stays in one room, and pairs are far enough apart."""
    occ = np.zeros((60, 20), bool)
    occ[28:32, :] = True
    w = GridWorld(occ, 0.1, np.zeros(2))
    q = sample_queries(w, 0.1, 30, seed=1, min_separation=1.5)
    left = q[:, [0, 2]] < 2.8
    assert np.all(left[:, 0] == left[:, 1])  # start and goal in the same room
    assert left[:, 0].any() and (~left[:, 0]).any()  # both rooms used
    assert np.all(np.linalg.norm(q[:, 2:] - q[:, :2], axis=1) >= 1.5)


def test_impossible_separation_and_no_space(box_world):
    w = box_world(nx=20, ny=20, resolution=0.1)
    with pytest.raises(InputError, match="could not find"):
        sample_queries(w, 0.1, 3, seed=0, min_separation=50.0)
    with pytest.raises(InputError, match="no free space"):
        sample_queries(w, 5.0, 3, seed=0)
    with pytest.raises(InputError, match=">= 0"):
        sample_queries(w, 0.1, -1, seed=0)
    assert sample_queries(w, 0.1, 0, seed=0).shape == (0, 4)


def test_sample_free_points(small_house, house_cm):
    pts, labs = sample_free_points(small_house, R, 50, np.random.default_rng(0), house_cm)
    assert pts.shape == (50, 2) and labs.shape == (50,)
    assert np.all(labs > 0)
    assert not any(house_cm.in_collision(p) for p in pts)


def test_json_round_trip(tmp_path, small_house, house_cm):
    q = sample_queries(small_house, R, 7, seed=9, collision=house_cm)
    path = tmp_path / "sub" / "q.json"
    save_queries(path, q)
    data = json.loads(path.read_text())
    assert isinstance(data, list) and len(data) == 7 and len(data[0]) == 4
    back = load_queries(path, small_house)
    np.testing.assert_allclose(back, q, atol=1e-6)
    assert not list(path.parent.glob(".*.tmp"))  # the atomic write leaves no temp file


def test_load_plan_records(tmp_path, small_house):
    """The records 'fbnt-ompl plan --json' writes are accepted as queries."""
    recs = [{"start": [1.0, 2.0], "goal": [3.0, 4.0], "path": []}, {"start": [0.5, 0.5], "goal": [-1.0, 0.0]}]
    path = tmp_path / "recs.json"
    path.write_text(json.dumps(recs))
    np.testing.assert_array_equal(load_queries(path, small_house), [[1, 2, 3, 4], [0.5, 0.5, -1, 0]])


def test_load_scen(room32, scen32):
    q = load_queries(scen32, room32)
    sc = load_scenarios(scen32, room32)
    assert q.shape == (341, 4)
    np.testing.assert_allclose(q[0], [21.5, 17.5, 9.5, 31.5])
    np.testing.assert_allclose(q[:, 2:], [s.goal for s in sc])


@pytest.mark.parametrize("text", ["[[1, 2, 3, 4]", "{not json", "", "[[1, 2, 3]]", "[[1, 2, 3, 4], [1, 2]]",
                                  '"hello"', "[[\"a\", 2, 3, 4]]"])
def test_malformed_json(tmp_path, small_house, text):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(InputError, match="bad.json"):
        load_queries(path, small_house)


def test_missing_file(tmp_path, small_house):
    with pytest.raises(InputError, match="absent.json"):
        load_queries(tmp_path / "absent.json", small_house)
