"""The learned cost-to-go: its values are the field's T (or its hard-max metric form); AIT* and LazyPRM* call it."""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from fbnt_ompl.ompl.objectives import FBNTCostToGo
from fbnt_ompl.ompl.setup import to_state
from fbnt_ompl.ompl.session import PlanSession


def _value(obj, space, a, b) -> float:
    sa, sb = to_state(space, a), to_state(space, b)
    return obj.motionCostHeuristic(sa(), sb()).value()


def test_heuristic_values_equal_the_field(trained_room):
    world, model = trained_room
    session = PlanSession(world, 0.1, "aitstar", heuristic="fbnt", model=model, heuristic_scale=0.8)
    si, space = session.ss.getSpaceInformation(), session.ss.getStateSpace()
    rng = np.random.default_rng(0)
    pts = rng.uniform(world.lo + 0.2, world.hi - 0.2, size=(10, 2, 2))
    time_obj = FBNTCostToGo(si, model, scale=0.8, form="time")
    m = model.cfg.model
    for a, b in pts:
        t, _ = model.time_and_grad(a[None], b[None])
        assert _value(time_obj, space, a, b) == pytest.approx(0.8 * t[0], rel=1e-6)
        metric = _value(session.objective, space, a, b)  # the default form: hard max of eq. 6's logsumexp
        assert 0.8 * t[0] - 1e-9 <= metric <= 0.8 * (t[0] + m.alpha * math.log(m.embedding)) + 1e-9


def test_metric_form_obeys_the_triangle_inequality(trained_room):
    world, model = trained_room
    session = PlanSession(world, 0.1, "aitstar", heuristic="fbnt", model=model)
    space = session.ss.getStateSpace()
    rng = np.random.default_rng(1)
    for a, b, c in rng.uniform(world.lo, world.hi, size=(50, 3, 2)):
        h = lambda p, q: _value(session.objective, space, p, q)  # noqa: E731
        assert h(a, c) <= h(a, b) + h(b, c) + 1e-9


def _first_solution(session):
    """Let the optimising planner stop at its first solution (any finite cost satisfies the objective), so
    the tests ask whether it solves, not how far it gets in a time that depends on the machine's load."""
    from fbnt_ompl.ompl import ob

    session.objective.setCostThreshold(ob.Cost(math.inf))
    return session


@pytest.mark.parametrize("planner", ["aitstar", "lazyprmstar"])
def test_planners_call_the_heuristic(trained_room, planner):
    world, model = trained_room
    session = _first_solution(PlanSession(world, 0.1, planner, heuristic="fbnt", model=model))
    rec = session.solve([0.4, 0.4], [3.5, 2.5], 30.0)
    assert session.objective.calls["motion"] + session.objective.calls["cost_to_go"] > 0
    assert rec["valid"], rec.get("reason")


def test_time_objective_motion_cost_is_the_integral_of_inverse_speed(trained_room):
    from fbnt_ompl.field.speed import motion_time, target_speed

    world, model = trained_room
    session = PlanSession(world, 0.1, "aitstar", objective="time")
    obj = session.objective
    # a straight motion whose clearance changes along it
    a, b = np.array([0.2, 0.15]), np.array([1.5, 1.4])  # from near the border wall towards the box
    s = np.linspace(0.0, 1.0, 20001)
    pts = a + s[:, None] * (b - a)
    inv = 1.0 / target_speed(world.distance(pts), 0.1, obj.speed)
    dense = np.linalg.norm(b - a) * float(np.mean(0.5 * (inv[1:] + inv[:-1])))
    assert inv.max() > 1.5 * inv.min()  # the speed does vary along this motion
    assert obj.motion_cost(a, b) == pytest.approx(dense, rel=0.02)  # the compiled integral
    assert motion_time(world, 0.1, obj.speed, a, b, obj.step) == pytest.approx(dense, rel=0.02)  # numpy twin
    assert obj.motion_cost(a, b) >= np.linalg.norm(b - a) / obj.s_max
    sa, sb = to_state(session.ss.getStateSpace(), a), to_state(session.ss.getStateSpace(), b)
    assert obj.motionCost(sa(), sb()).value() == pytest.approx(obj.motion_cost(a, b))


def test_compiled_eq6_matches_the_model(trained_room):
    from fbnt_ompl.field.kernels.fbnt import time_pair

    world, model = trained_room
    rng = np.random.default_rng(5)
    m = model.cfg.model
    for ea, eb in rng.normal(size=(20, 2, m.embedding)):
        assert time_pair(ea, eb, m.alpha, m.beta, m.groups) == pytest.approx(float(model.time_from_embeddings_np(ea, eb)))
    session = PlanSession(world, 0.1, "aitstar", heuristic="fbnt", model=model, objective="time", heuristic_scale=0.7)
    for a, b in rng.uniform(world.lo, world.hi, size=(10, 2, 2)):
        t, _ = model.time_and_grad(a[None], b[None])
        assert session.objective.learned(a, b) == pytest.approx(0.7 * t[0], rel=1e-6)


def test_learned_time_heuristic_never_exceeds_the_motion_cost(trained_room):
    world, model = trained_room
    session = PlanSession(world, 0.1, "aitstar", heuristic="fbnt", model=model, objective="time")
    obj = session.objective
    rng = np.random.default_rng(3)
    used_field = 0
    for a, b in rng.uniform(world.lo, world.hi, size=(300, 2, 2)):
        h, c = obj.motion_heuristic(a, b), obj.motion_cost(a, b)
        assert h <= c + 1e-12
        assert obj.motion_cost(a, b, cap=0.5 * c) == pytest.approx(0.5 * c)  # stops at the cap
        assert h >= np.linalg.norm(b - a) / obj.s_max - 1e-12
        used_field += h > np.linalg.norm(b - a) / obj.s_max + 1e-9
    assert used_field > 30  # the learned T does tighten the bound on many pairs


@pytest.mark.parametrize("planner", ["bitstar", "aitstar", "lazyprmstar"])
def test_planners_call_the_learned_time_heuristic_and_solve(trained_room, planner):
    world, model = trained_room
    session = _first_solution(PlanSession(world, 0.1, planner, heuristic="fbnt", model=model, objective="time",
                                          seed=4))
    rec = session.solve([0.4, 0.4], [3.5, 2.5], 30.0)
    assert session.objective.calls["motion"] + session.objective.calls["cost_to_go"] > 0
    assert rec["valid"], rec.get("reason")
    if planner == "bitstar":
        assert not session.planner.inner.getPruning()  # see fbnt_ompl.ompl.objectives.LEARNED_BITSTAR_PRUNING


def test_euclidean_length_objective_is_made_in_cxx(small_house):
    from fbnt_ompl.ompl import ob, og
    from fbnt_ompl.ompl.objectives import make_objective, path_length_objective
    from fbnt_ompl.ompl.scene import Scene

    scene = Scene.build(small_house, 0.2)
    si = scene.si
    a, b = to_state(si.getStateSpace(), [0.0, 0.0]), to_state(si.getStateSpace(), [0.3, 0.4])

    def cost_of(objective):
        objective.motionCost = types.MethodType(lambda self, s1, s2: ob.Cost(7.0), objective)
        path = og.PathGeometric(si)
        path.append(a())
        path.append(b())
        return path.cost(objective).value()

    assert cost_of(path_length_objective(si)) == pytest.approx(0.5)  # OMPL called its own motionCost
    assert cost_of(ob.PathLengthOptimizationObjective(si)) == 7.0  # one made from Python is looked up
    made = make_objective(scene, "euclidean", objective="length")
    assert made.getDescription() == "Path Length" and cost_of(made) == pytest.approx(0.5)
