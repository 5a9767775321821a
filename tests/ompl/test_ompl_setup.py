"""The OMPL layer: validity checker vs. the FCL model, motion resolution, state and path conversions."""

from __future__ import annotations

import gc
import types

import numpy as np
import pytest

from fbnt_ompl.ompl import ob, og
from fbnt_ompl.core.collision import CollisionModel
from fbnt_ompl.ompl.scene import Scene
from fbnt_ompl.core.world import GridWorld
from fbnt_ompl.ompl.setup import (
    array_to_path,
    make_simple_setup,
    own_motion_validator,
    DiscMotionValidator,
    make_space,
    motion_resolution,
    path_to_array,
    real_vector_space,
    state_to_array,
    to_state,
)


@pytest.fixture(scope="module")
def house_scene(small_house):
    return Scene.build(small_house, 0.2)


@pytest.fixture(scope="module")
def house_setup(house_scene):
    return house_scene.ss


def test_space_bounds(small_house):
    space = make_space(small_house)
    b = space.getBounds()
    assert space.getDimension() == 2
    assert [b.low[0], b.low[1], b.high[0], b.high[1]] == pytest.approx([-12.5, -12.5, 12.5, 12.5])


def test_checker_matches_collision_model(small_house, house_setup):
    si = house_setup.getSpaceInformation()
    checker = house_setup.getSpaceInformation().getStateValidityChecker()
    cm = CollisionModel(small_house, 0.2)  # an independent model of the same world
    rng = np.random.default_rng(7)
    # random points over the map, plus points in the house where validity is mixed
    pts = rng.uniform(small_house.lo, small_house.hi, size=(1500, 2))
    inner = rng.uniform([-6, -6], [8, 6], size=(1500, 2))
    space = si.getStateSpace()
    n_valid = 0
    before = checker.calls
    for q in np.vstack([pts, inner]):
        s = to_state(space, q)
        v = checker.isValid(s())
        assert v == (not cm.in_collision(q)), q
        assert si.isValid(s()) == v
        n_valid += v
    assert 50 < n_valid < 2900  # both kinds were exercised
    assert checker.calls - before == 2 * 3000


def test_checker_rejects_out_of_bounds_even_if_fcl_is_free(house_setup, house_scene):
    si = house_setup.getSpaceInformation()
    s = to_state(si.getStateSpace(), [20.0, 0.0])  # 7.5 m past the border: beyond the 1 m walls
    assert not house_scene.collision.in_collision([20.0, 0.0])
    assert not house_setup.getSpaceInformation().getStateValidityChecker().isValid(s())


def test_checker_clearance(small_house, house_setup, house_scene):
    space = house_setup.getStateSpace()
    cm = house_scene.collision
    idx = np.argwhere(small_house.signed_distance_grid > 0.6)[0]
    q = small_house.origin + (idx + 0.5) * small_house.resolution
    s = to_state(space, q)  # hold the State: its raw pointer dies with it
    assert house_setup.getSpaceInformation().getStateValidityChecker().clearance(s()) == pytest.approx(cm.clearance(q))
    wall = small_house.origin + (np.argwhere(small_house.signed_distance_grid < -0.2)[0] + 0.5) * small_house.resolution
    sw = to_state(space, wall)
    assert house_setup.getSpaceInformation().getStateValidityChecker().clearance(sw()) == 0.0


@pytest.mark.parametrize("resolution, radius, step", [(0.05, 0.2, 0.025), (0.05, 0.08, 0.02), (1.0, 0.3, 0.075), (0.1, 1.0, 0.05)])
def test_motion_resolution(resolution, radius, step, box_world):
    w = box_world(nx=30, ny=20, resolution=resolution)
    assert motion_resolution(w, radius) == pytest.approx(step)
    ss = make_simple_setup(w, radius)
    si = ss.getSpaceInformation()
    extent = ss.getStateSpace().getMaximumExtent()
    assert extent == pytest.approx(np.linalg.norm(w.extent))
    assert si.getStateValidityCheckingResolution() * extent == pytest.approx(step)


def test_motion_validator_sees_thin_wall():
    """A motion across a one-cell wall is rejected (the step is finer than the wall)."""
    occ = np.zeros((40, 20), bool)
    occ[20, :] = True
    w = GridWorld(occ, 0.1, np.zeros(2))
    ss = make_simple_setup(w, 0.05)
    si = ss.getSpaceInformation()
    space = ss.getStateSpace()
    a, b, c = to_state(space, [1.0, 1.0]), to_state(space, [3.0, 1.0]), to_state(space, [1.5, 1.8])
    assert si.isValid(a()) and si.isValid(b())
    assert not si.checkMotion(a(), b())
    assert si.checkMotion(a(), c())


def test_state_round_trip(box_world):
    space = make_space(box_world())
    q = np.array([0.123456789, 3.987654321])
    s = to_state(space, q)
    np.testing.assert_array_equal(state_to_array(s(), 2), q)
    np.testing.assert_array_equal(state_to_array(s, 2), q)
    space3 = ob.RealVectorStateSpace(3)
    q3 = np.array([1.0, -2.5, 7.25])
    s3 = to_state(space3, q3)
    np.testing.assert_array_equal(state_to_array(s3(), 3), q3)


def test_path_round_trip(house_setup):
    si = house_setup.getSpaceInformation()
    rng = np.random.default_rng(3)
    pts = rng.uniform(-5, 5, size=(7, 2))
    path = array_to_path(si, pts)
    assert isinstance(path, og.PathGeometric)
    assert path.getStateCount() == 7
    np.testing.assert_array_equal(path_to_array(path, 2), pts)
    assert path.length() == pytest.approx(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    empty = path_to_array(og.PathGeometric(si), 2)
    assert empty.shape == (0, 2)


def test_scene_shares_one_collision_model(small_house, house_scene):
    assert house_scene.world is small_house
    assert house_scene.collision.robot_radius == 0.2 and house_scene.robot_radius == 0.2
    assert house_scene.si.getStateValidityChecker().collision is house_scene.collision
    assert house_scene.validator.collision is house_scene.collision


def test_polyline_check_agrees_with_motion_checks(small_house, house_setup):
    """``DiscMotionValidator.check_polyline`` is one vectorised call over the same states as ``checkMotion``."""
    si = house_setup.getSpaceInformation()
    motion = own_motion_validator(si)
    assert isinstance(motion, DiscMotionValidator)
    space = house_setup.getStateSpace()
    rng = np.random.default_rng(3)
    agree = {True: 0, False: 0}
    for _ in range(60):
        pts = rng.uniform([-4.0, -4.0], [4.0, 4.0], size=(int(rng.integers(2, 6)), 2))
        pts = np.cumsum(np.vstack([pts[:1], 0.4 * (pts[1:] - pts[:1])]), axis=0)  # short hops from a random start
        states = [to_state(space, q) for q in pts]
        each = all(motion.checkMotion(a(), b()) for a, b in zip(states[:-1], states[1:]))
        assert motion.check_polyline(pts) == each
        agree[each] += 1
    assert agree[True] and agree[False]  # both outcomes were exercised


def test_motion_validator_replaced_by_the_user_is_not_taken_for_ours(small_house):
    ss = make_simple_setup(small_house, 0.2)
    si = ss.getSpaceInformation()
    si.setMotionValidator(ob.DiscreteMotionValidator(si))  # OMPL's own: the fast path must not be used
    assert own_motion_validator(si) is None


def test_scene_takes_a_collision_model_of_its_own_world_only(small_house):
    cm = CollisionModel(small_house, 0.2)
    assert Scene.build(small_house, 0.2, collision=cm).collision is cm
    with pytest.raises(ValueError, match="another world or robot radius"):
        Scene.build(small_house, 0.3, collision=cm)


def _overridden(obj, name, fn):
    """``obj`` with method ``name`` replaced on the instance: OMPL calls it only if ``obj`` was made from Python."""
    setattr(obj, name, types.MethodType(fn, obj))
    return obj


@pytest.mark.parametrize("dim", [2, 3])
def test_space_is_made_in_cxx(dim):
    space = real_vector_space(dim)
    assert space.getDimension() == dim
    bounds = ob.RealVectorBounds(dim)
    bounds.setLow(0.0)
    bounds.setHigh(1.0)
    space.setBounds(bounds)
    a, b = to_state(space, [0.0] * dim), to_state(space, [0.3, 0.4] + [0.0] * (dim - 2))
    si = ob.SpaceInformation(_overridden(space, "distance", lambda self, s1, s2: 123.0))
    assert si.distance(a(), b()) == pytest.approx(0.5)  # OMPL did not look for a Python override
    python_made = ob.RealVectorStateSpace(dim)
    python_made.setBounds(bounds)
    si = ob.SpaceInformation(_overridden(python_made, "distance", lambda self, s1, s2: 123.0))
    assert si.distance(a(), b()) == 123.0  # the check above can fail
    with pytest.raises(ValueError, match="expected 2 or 3"):
        real_vector_space(4)


def test_setup_space_outlives_its_maker(small_house):
    ss = make_simple_setup(small_house, 0.2)
    gc.collect()
    space = ss.getStateSpace()
    assert space.getDimension() == 2 and space.getBounds().high[0] == pytest.approx(12.5)


@pytest.mark.parametrize("seed", range(3))
def test_the_checks_of_an_occupancy_map_say_what_fcl_says(seed):
    """On a coarse occupancy map (1 m cells, a 0.2 m robot) the planners' check (the exact grid test) and FCL agree on
    every random point, and the first point of a batch in collision is the first FCL finds."""
    from fbnt_ompl.ompl.setup import first_collision

    rng = np.random.default_rng(seed)
    occ = rng.random((24, 24)) < 0.25
    world = GridWorld(occupied=occ, resolution=1.0, origin=np.zeros(2), name=f"coarse{seed}")
    col = CollisionModel(world, 0.2)
    pts = rng.uniform(0.0, 24.0, size=(600, 2))
    fcl_hits = np.array([col.in_collision(p) for p in pts])
    assert fcl_hits.any() and (~fcl_hits).any()
    assert np.array_equal([first_collision(col, p[None]) == 0 for p in pts], fcl_hits)
    assert first_collision(col, pts) == int(np.argmax(fcl_hits))
    assert first_collision(col, pts[~fcl_hits]) == -1
