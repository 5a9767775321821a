"""FBNTPlanner inside SimpleSetup: solves, honours time limits, reports statuses, repairs."""

from __future__ import annotations

import numpy as np
import pytest

from fbnt_ompl._ompl import ob
from fbnt_ompl.errors import InputError
from fbnt_ompl.field.checkpoint import save_field
from fbnt_ompl.ompl_setup import make_simple_setup, path_to_array, to_state
from fbnt_ompl.planners.fbnt import FBNTPlanner, load_model
from fbnt_ompl.queries import sample_queries
from fbnt_ompl.validate import Validator

R = 0.1


def _solve(ss, planner, start, goal, seconds=2.0):
    ss.setPlanner(planner)
    ss.clear()
    space = ss.getStateSpace()
    ss.setStartAndGoalStates(to_state(space, start), to_state(space, goal))
    return ss.solve(seconds)


def test_solves_seeded_queries_with_valid_paths(trained_room):
    world, model = trained_room
    ss = make_simple_setup(world, R)
    planner = FBNTPlanner(ss.getSpaceInformation(), model)
    validator = Validator(world, R)
    queries = sample_queries(world, R, 20, seed=5)
    exact = 0
    for q in queries:
        status = _solve(ss, planner, q[:2], q[2:])
        if status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION:
            exact += 1
            verdict = validator(path_to_array(ss.getSolutionPath(), 2), q[:2], q[2:])
            assert verdict.valid, verdict.reason  # EXACT is only ever reported for valid paths
    # This tiny field (5k parameters, seconds of training) solves about half of such queries (15/30
    # measured on seed 5); the full-size figures are in benchmarks/README_field.md.
    assert exact >= 6, f"only {exact}/20 queries solved"


def test_tiny_time_limit(trained_room):
    world, model = trained_room
    ss = make_simple_setup(world, R)
    planner = FBNTPlanner(ss.getSpaceInformation(), model, max_steps=10**6, tolerance=1e-9)
    status = _solve(ss, planner, [0.3, 0.3], [3.7, 2.7], seconds=0.05)
    assert status.getStatus() in (ob.PlannerStatus.TIMEOUT, ob.PlannerStatus.APPROXIMATE_SOLUTION)
    assert planner.last_stats["descent_steps"] < 10**6


def test_invalid_start_and_goal(trained_room):
    world, model = trained_room
    ss = make_simple_setup(world, R)
    planner = FBNTPlanner(ss.getSpaceInformation(), model)
    inside_box = [2.0, 1.5]
    assert _solve(ss, planner, inside_box, [0.5, 0.5]).getStatus() == ob.PlannerStatus.INVALID_START
    assert _solve(ss, planner, [0.5, 0.5], inside_box).getStatus() == ob.PlannerStatus.INVALID_GOAL


def test_model_for_another_map_is_an_error(trained_room, walled_room_world, tmp_path):
    world, model = trained_room
    path = tmp_path / "room.pt"
    save_field(path, model, world)
    other = walled_room_world
    with pytest.raises(InputError, match="trained on map"):
        load_model(path, world=other, robot_radius=R)
    assert load_model(path, world=other, robot_radius=R, force=True) is not None
    with pytest.raises(InputError, match="robot radius"):
        load_model(path, world=world, robot_radius=0.3)


def test_broken_path_is_repaired(trained_room, walled_room_world):
    """The field never saw the new wall, so its path crosses it: repair replans only that stretch."""
    _, model = trained_room
    world = walled_room_world
    ss = make_simple_setup(world, R)
    start, goal = np.array([1.0, 0.6]), np.array([3.0, 0.6])
    plain = FBNTPlanner(ss.getSpaceInformation(), model)
    assert _solve(ss, plain, start, goal).getStatus() != ob.PlannerStatus.EXACT_SOLUTION
    assert not plain.repaired
    fixing = FBNTPlanner(ss.getSpaceInformation(), model, repair=True)
    assert _solve(ss, fixing, start, goal, seconds=5.0).getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    assert fixing.repaired
    data = ob.PlannerData(ss.getSpaceInformation())
    fixing.getPlannerData(data)
    assert data.properties["repaired BOOLEAN"] == "1"
    verdict = Validator(world, R)(path_to_array(ss.getSolutionPath(), 2), start, goal)
    assert verdict.valid, verdict.reason
