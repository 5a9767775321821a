"""FBNTPlanner inside SimpleSetup: solves, what its switches add, honours time limits, reports statuses, repairs.

The field is the tiny open-room field committed under tests/fixtures/ (``trained_room``; recipe in
tests/helpers.py). The descent on it is deterministic; only the repair (RRTConnect) draws from OMPL's
random stream, and its assertion holds for any stream. The thresholds below hold with a margin for the committed
field under other kernels and thread counts and for fields of the same recipe trained with seeds 0-4
(``scripts/measure_fixture_margins.py`` prints the counts).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from fbnt_ompl.ompl import ob
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.checkpoint import save_field
from fbnt_ompl.descent.descent import CHUNK
from fbnt_ompl.descent.options import DEFAULT_GUARD
from fbnt_ompl.ompl.setup import make_simple_setup, path_to_array, to_state
from fbnt_ompl.ompl.planners.fbnt import FBNTPlanner, load_model
from fbnt_ompl.core.queries import sample_queries
from fbnt_ompl.core.validate import Validator

R = 0.1


def _solve(ss, planner, start, goal, seconds=2.0):
    ss.setPlanner(planner)
    ss.clear()
    space = ss.getStateSpace()
    ss.setStartAndGoalStates(to_state(space, start), to_state(space, goal))
    return ss.solve(seconds)


def _count_exact(ss, planner, world, queries) -> int:
    """Queries solved exactly by ``planner``; every exact path must also pass the validator."""
    validator = Validator(world, R)
    exact = 0
    for q in queries:
        status = _solve(ss, planner, q[:2], q[2:], seconds=10.0)
        if status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION:
            exact += 1
            verdict = validator(path_to_array(ss.getSolutionPath(), 2), q[:2], q[2:])
            assert verdict.valid, verdict.reason  # EXACT is only ever reported for valid paths
    return exact


@pytest.fixture(scope="module")
def room_queries(trained_room):
    """60 seeded queries in the open room (the field's own map)."""
    world, _ = trained_room
    return sample_queries(world, R, 60, seed=5)


def test_default_planner_with_world_solves_seeded_queries(trained_room, room_queries):
    """The planner as ``make_planner`` builds it (world given: guard, fallback, boundary following, subgoals)."""
    world, model = trained_room
    ss = make_simple_setup(world, R)
    planner = FBNTPlanner(ss.getSpaceInformation(), model, world=world, robot_radius=R)
    assert planner.guard is not None and planner.fallback and planner.follow > 0 and planner.subgoals
    exact = _count_exact(ss, planner, world, room_queries)
    # 60/60 with the committed field and with fields of training seeds 1-4
    assert exact >= 58, f"only {exact}/60 queries solved"


def test_clearance_guard_adds_successes(trained_room, room_queries):
    """Guard on against off, the rest equal (world given, fallback on, no subgoals, no boundary following)."""
    world, model = trained_room
    ss = make_simple_setup(world, R)
    si = ss.getSpaceInformation()
    counts = {}
    for guard in (DEFAULT_GUARD, None):
        planner = FBNTPlanner(si, model, world=world, robot_radius=R, guard=guard, subgoals=False, follow=0)
        assert (planner.guard is not None) == (guard is not None)
        counts[guard] = _count_exact(ss, planner, world, room_queries)
    # committed field: 59/60 with the guard, 41/60 without; training seeds 1-4: 57-60 against 37-49 (differences 11-22)
    assert counts[DEFAULT_GUARD] >= counts[None] + 10, counts
    assert counts[DEFAULT_GUARD] >= 55, counts


def test_fallback_adds_successes(trained_room, room_queries):
    """Fallback on against off for the planner without a world (no guard, no subgoals, no boundary following).

    With the guard on this map the fallback changes nothing (58/60 both ways): the guarded descent stalls
    elsewhere than in the field's spurious minima that the one-sided descents escape.
    """
    world, model = trained_room
    ss = make_simple_setup(world, R)
    si = ss.getSpaceInformation()
    counts = {}
    for fallback in (True, False):
        planner = FBNTPlanner(si, model, fallback=fallback)
        assert planner.guard is None and not planner.subgoals
        counts[fallback] = _count_exact(ss, planner, world, room_queries)
    # committed field: 41/60 with the fallback, 36/60 without; training seeds 1-4: 37-49 against 32-42 (differences 1-7)
    assert counts[True] > counts[False], counts
    assert counts[True] >= 34, counts


TINY_LIMIT_S = 1e-6
TINY_SLACK_S = 0.05
"""1 us has passed before the descent's first poll (the start and goal checks alone take longer); the solve
must then return at once: within the limit plus this slack."""


@pytest.mark.parametrize("with_world", [False, True])
def test_tiny_time_limit_returns_timeout(trained_room, with_world):
    world, model = trained_room
    ss = make_simple_setup(world, R)
    planner = FBNTPlanner(ss.getSpaceInformation(), model, world=world if with_world else None, robot_radius=R,
                          max_steps=10**6, tolerance=1e-9)
    ss.setPlanner(planner)
    ss.setup()  # the subgoal graph (with the world) is built here, outside the timed solve
    t0 = time.perf_counter()
    status = _solve(ss, planner, [0.3, 0.3], [3.7, 2.7], seconds=TINY_LIMIT_S)
    wall = time.perf_counter() - t0
    assert status.getStatus() == ob.PlannerStatus.TIMEOUT
    assert planner.last_stats["descent_steps"] == 0
    assert wall < TINY_LIMIT_S + TINY_SLACK_S, wall


@pytest.mark.parametrize("with_world", [False, True])
def test_polls_the_termination_condition(trained_room, with_world, counting_condition, monkeypatch):
    """The descent polls before each chunk of CHUNK steps and ends at the first poll that says stop.

    With ``tolerance`` 1e-9 the ends never meet and a stall needs 300 steps without progress (also for the first
    descent before the subgoal chains, set so here), so without the condition this descent would run past 2 chunks;
    stopped by the 3rd poll it took exactly 2 chunks.
    """
    from fbnt_ompl.descent import subgoals

    monkeypatch.setattr(subgoals, "FIRST_PATIENCE", subgoals.PATIENCE)  # 300, the stall rule above
    world, model = trained_room
    ss = make_simple_setup(world, R)
    planner = FBNTPlanner(ss.getSpaceInformation(), model, world=world if with_world else None, robot_radius=R,
                          max_steps=10**6, tolerance=1e-9)
    ss.setPlanner(planner)
    space = ss.getStateSpace()
    ss.setStartAndGoalStates(to_state(space, [0.3, 0.3]), to_state(space, [3.7, 2.7]))
    cond = counting_condition(3)
    status = ss.solve(cond.ptc)
    assert status.getStatus() == ob.PlannerStatus.TIMEOUT
    assert planner.last_stats["descent_steps"] == 2 * CHUNK
    # after the poll that said stop, the subgoal step (with the world) and the status check poll again
    assert 3 <= cond.calls <= 5, cond.calls
    free_run = counting_condition(10**9)
    ss.clear()
    ss.solve(free_run.ptc)
    assert planner.last_stats["descent_steps"] > 2 * CHUNK  # the same query, unstopped, goes on


def test_invalid_start_and_goal(trained_room):
    world, model = trained_room
    ss = make_simple_setup(world, R)
    planner = FBNTPlanner(ss.getSpaceInformation(), model)
    inside_box = [2.0, 1.5]
    assert _solve(ss, planner, inside_box, [0.5, 0.5]).getStatus() == ob.PlannerStatus.INVALID_START
    assert _solve(ss, planner, [0.5, 0.5], inside_box).getStatus() == ob.PlannerStatus.INVALID_GOAL


def test_field_that_raises_is_a_crash(trained_room):
    """An exception inside the field's descent is caught in ``solve``: CRASH, no solution path."""
    world, model = trained_room
    ss = make_simple_setup(world, R)
    planner = FBNTPlanner(ss.getSpaceInformation(), model)

    def broken(*args, **kwargs):
        raise RuntimeError("field bug")

    planner.fast.descend = broken  # this planner's own compiled twin
    assert _solve(ss, planner, [0.5, 0.5], [3.5, 2.5]).getStatus() == ob.PlannerStatus.CRASH
    assert not ss.haveSolutionPath()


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
    assert _solve(ss, plain, start, goal).getStatus() == ob.PlannerStatus.APPROXIMATE_SOLUTION
    assert not plain.repaired
    # the approximate solution is the valid prefix up to the wall: every motion passes, it stops short of the goal
    prefix = ss.getSolutionPath()
    assert prefix.check()
    assert np.allclose(path_to_array(prefix, 2)[0], start) and path_to_array(prefix, 2)[-1, 0] < 1.9 - R
    fixing = FBNTPlanner(ss.getSpaceInformation(), model, repair=True)
    assert _solve(ss, fixing, start, goal, seconds=5.0).getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    assert fixing.repaired
    data = ob.PlannerData(ss.getSpaceInformation())
    fixing.getPlannerData(data)
    assert data.properties["repaired BOOLEAN"] == "1"
    verdict = Validator(world, R)(path_to_array(ss.getSolutionPath(), 2), start, goal)
    assert verdict.valid, verdict.reason


def test_simplification_never_makes_a_valid_path_invalid(trained_room):
    """Dropping waypoints (RDP) can cut a corner into an obstacle: the planner then keeps the path as it is."""
    world, model = trained_room
    ss = make_simple_setup(world, R)
    planner = FBNTPlanner(ss.getSpaceInformation(), model, world=world, robot_radius=R, simplify_tolerance=0.6)
    round_box = np.array([[1.4, 1.5], [1.55, 1.95], [2.0, 2.0], [2.45, 1.95], [2.6, 1.5]])  # over the 0.6 m box
    assert not planner._stretches(round_box)
    np.testing.assert_array_equal(planner._simplified(round_box), round_box)  # RDP alone: through the box
    open_floor = np.array([[0.3, 0.3], [0.8, 0.32], [1.3, 0.3]])  # nothing in the way: simplified
    np.testing.assert_array_equal(planner._simplified(open_floor), open_floor[[0, 2]])


def test_refinement_makes_paths_faster_and_never_slower(trained_room, room_queries):
    """The planner with and without refinement on the same queries: every refined path is valid and no slower
    under the travel-time objective, and together they are faster."""
    from fbnt_ompl.evaluate.quality import path_time

    world, model = trained_room
    ss = make_simple_setup(world, R)
    validator = Validator(world, R)
    times = {}
    for refine in (True, False):
        planner = FBNTPlanner(ss.getSpaceInformation(), model, world=world, robot_radius=R, refine=refine)
        assert planner.settings()["refine"] == str(int(refine))
        times[refine] = []
        for q in room_queries[:20]:
            assert _solve(ss, planner, q[:2], q[2:]).getStatus() == ob.PlannerStatus.EXACT_SOLUTION
            path = path_to_array(ss.getSolutionPath(), 2)
            assert validator(path, q[:2], q[2:]).valid
            times[refine].append(path_time(world, R, model.cfg.speed, path))
    on, off = np.array(times[True]), np.array(times[False])
    assert np.all(on <= off * (1 + 1e-6)), (on / off).round(3)
    assert on.sum() < 0.9 * off.sum(), (on.sum(), off.sum())  # committed field: 0.19


def test_a_stored_subgoal_graph_is_checked_again_for_a_larger_robot(trained_room, tmp_path):
    """A checkpoint's subgoal graph was built for the training's robot radius; planning for a larger robot (force),
    every chained edge is checked against that robot's motion checks before use and dropped when it fails, so every
    exact path is valid for the larger robot."""
    from fbnt_ompl.descent.descent import ClearanceGuard
    from fbnt_ompl.descent.subgoals import build_graph, graph_to_dict

    world, model = trained_room
    guard = ClearanceGuard.from_world(world, R, DEFAULT_GUARD)
    graph = build_graph(model.fast, world, R, guard)
    path = tmp_path / "room.pt"
    save_field(path, model, world, extra={"subgoals": graph_to_dict(graph, DEFAULT_GUARD)})
    big = 0.25
    ss = make_simple_setup(world, big)
    planner = FBNTPlanner(ss.getSpaceInformation(), path, world=world, robot_radius=big, force=True)
    validator = Validator(world, big)
    queries = sample_queries(world, big, 30, seed=3)
    too_close = {e for e, p in graph.edges.items() if not planner.path_is_valid(p)}
    assert too_close and len(too_close) < len(graph.edges)  # stored edges the larger robot cannot take, and others
    exact, chained, verified = 0, 0, 0
    for q in queries:
        if _solve(ss, planner, q[:2], q[2:], seconds=10.0).getStatus() == ob.PlannerStatus.EXACT_SOLUTION:
            exact += 1
            verdict = validator(path_to_array(ss.getSolutionPath(), 2), q[:2], q[2:])
            assert verdict.valid, verdict.reason
        chained += planner.last_stats.get("descent_mode") == 4
        # the edges a chain took were checked for this robot first (_solve clears the graph between queries)
        verified += len(planner.graph.verified)
        assert not planner.graph.verified & too_close
    assert exact >= 15 and chained >= 1 and verified >= 1


def test_the_subgoal_graph_and_its_checked_edges_outlive_a_query(trained_room, tmp_path):
    """Between queries (``clearQuery``, as ``plan_query`` calls it) the planner keeps its copy of the graph, with the
    edges it checked and dropped; ``clear`` starts again from the graph as built."""
    from fbnt_ompl.descent.descent import ClearanceGuard
    from fbnt_ompl.descent.subgoals import build_graph, graph_to_dict
    from fbnt_ompl.ompl.planners import plan_query

    world, model = trained_room
    guard = ClearanceGuard.from_world(world, R, DEFAULT_GUARD)
    path = tmp_path / "room.pt"
    save_field(path, model, world, extra={"subgoals": graph_to_dict(build_graph(model.fast, world, R, guard),
                                                                    DEFAULT_GUARD)})
    big = 0.25  # a larger robot than the graph's: some stored edges fail its checks and are dropped
    ss = make_simple_setup(world, big)
    planner = FBNTPlanner(ss.getSpaceInformation(), path, world=world, robot_radius=big, force=True)
    ss.setPlanner(planner)
    graphs, verified, dropped = set(), [], []
    for q in sample_queries(world, big, 30, seed=3):
        plan_query(ss, q[:2], q[2:], 10.0)
        graphs.add(id(planner.graph))
        verified.append(set(planner.graph.verified))
        dropped.append(planner.graph.dropped)
    assert len(graphs) == 1
    assert all(a <= b for a, b in zip(verified, verified[1:])) and verified[-1]
    assert dropped == sorted(dropped) and dropped[-1] > 0
    planner.clear()
    assert planner.graph is None
