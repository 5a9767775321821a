"""Ways 1 and 2 of using the field in OMPL's optimising planners: T as the best estimate, and the fbnt path as seeds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fbnt_ompl.ompl import ob
from fbnt_ompl.ompl.objectives import (EstimateLengthObjective, EstimateTravelTimeObjective,
                                       SeedableLengthObjective, SeedableTravelTimeObjective)
from fbnt_ompl.ompl.seeding import SeedInstaller, SeededStateSampler
from fbnt_ompl.ompl.session import PlanSession
from fbnt_ompl.ompl.setup import make_simple_setup, state_to_array, to_state

R = 0.1
START, GOAL = np.array([0.4, 0.4]), np.array([3.5, 2.5])


def _first_solution(session):
    """Stop at the first solution, so the tests ask whether the planner solves, not how far it gets."""
    session.objective.setCostThreshold(ob.Cost(math.inf))
    return session


def test_seeded_sampler_returns_the_seeds_first_then_uniform_samples(trained_room):
    world, _ = trained_room
    ss = make_simple_setup(world, R)
    space = ss.getStateSpace()
    seeds = np.array([[1.0, 1.0], [1.5, 1.2], [2.0, 1.4]])
    sampler = SeededStateSampler(space, seeds)
    s = ob.State(space)
    got = []
    for _ in range(40):
        sampler.sampleUniform(s())
        got.append(state_to_array(s(), 2))
    got = np.array(got)
    np.testing.assert_array_equal(got[:3], seeds)
    assert sampler.used == 3 and sampler.calls == 40
    rest = got[3:]
    assert np.all(rest >= world.lo) and np.all(rest <= world.hi)
    assert len(np.unique(rest.round(6), axis=0)) == len(rest)  # fresh random states, no seed repeated
    assert rest.std(axis=0).min() > 0.3  # spread over the 4 x 3 m room


def test_installer_reaches_the_planners_samplers_and_is_removed(trained_room):
    world, _ = trained_room
    ss = make_simple_setup(world, R)
    space = ss.getStateSpace()
    inst = SeedInstaller(space)
    inst.install(np.array([[1.0, 1.0]]))
    first = space.allocStateSampler()
    s = ob.State(space)
    first.sampleUniform(s())
    assert np.array_equal(state_to_array(s(), 2), [1.0, 1.0]) and inst.used == 1
    inst.remove()
    assert not isinstance(space.allocStateSampler(), SeededStateSampler)


@pytest.mark.parametrize("planner", ["bitstar", "eitstar", "rrtstar"])
@pytest.mark.parametrize("objective", ["time", "length"])
def test_seeded_planners_use_the_fbnt_path_and_solve(trained_room, planner, objective):
    world, model = trained_room
    session = _first_solution(PlanSession(world, R, planner, heuristic="fbnt-seed", model=model,
                                          objective=objective))
    kind = SeedableTravelTimeObjective if objective == "time" else SeedableLengthObjective
    assert isinstance(session.objective, kind)
    rec = session.solve(START, GOAL, 30.0)
    assert rec["valid"] and rec["status"] == "exact", rec
    stats = session.planner.last_stats
    # the planner drew seeds (it may stop at its first solution before it has drawn them all)
    assert stats["seeds"] > 0 and 0 < stats["seeds_used"] <= stats["seeds"], stats
    assert stats["seed_s"] > 0
    assert session.planner.settings()["seeded"] == "1"
    assert not isinstance(session.ss.getStateSpace().allocStateSampler(), SeededStateSampler)  # removed again


def test_seedable_objectives_keep_the_costs_and_bounds(trained_room):
    """The seedable twins cost a motion as the plain objectives do, and their bounds stay below the cost."""
    world, model = trained_room
    plain = PlanSession(world, R, "bitstar", objective="time", model=model).objective
    seeded = PlanSession(world, R, "bitstar", heuristic="fbnt-seed", objective="time", model=model).objective
    length = PlanSession(world, R, "bitstar", heuristic="fbnt-seed", objective="length", model=model).objective
    space = make_simple_setup(world, R).getStateSpace()
    for a, b in np.random.default_rng(2).uniform(world.lo + 0.2, world.hi - 0.2, (20, 2, 2)):
        sa, sb = to_state(space, a), to_state(space, b)
        cost = seeded.motionCost(sa(), sb()).value()
        assert cost == pytest.approx(plain.motionCost(sa(), sb()).value(), rel=1e-12)
        assert seeded.motionCostHeuristic(sa(), sb()).value() <= cost
        assert length.motionCost(sa(), sb()).value() == pytest.approx(np.linalg.norm(b - a), rel=1e-12)
        assert length.motionCostHeuristic(sa(), sb()).value() <= length.motionCost(sa(), sb()).value()


@pytest.mark.parametrize("objective", ["time", "length"])
def test_estimate_is_the_field_and_the_bound_is_euclidean(trained_room, objective):
    """EIT* receives T as the best estimate and the Euclidean bound as the heuristic (checked through the objective
    it plans with), and solves."""
    world, model = trained_room
    session = _first_solution(PlanSession(world, R, "eitstar", heuristic="fbnt-estimate", model=model,
                                          objective=objective))
    obj = session.objective
    assert isinstance(obj, EstimateTravelTimeObjective if objective == "time" else EstimateLengthObjective)
    space = session.ss.getStateSpace()
    for a, b in np.random.default_rng(3).uniform(world.lo + 0.2, world.hi - 0.2, (10, 2, 2)):
        sa, sb = to_state(space, a), to_state(space, b)
        t, _ = model.time_and_grad(a[None], b[None])
        assert obj.motionCostBestEstimate(sa(), sb()).value() == pytest.approx(t[0], rel=1e-5)
        assert obj.motionCostHeuristic(sa(), sb()).value() == pytest.approx(np.linalg.norm(b - a), rel=1e-6)
    before = obj.estimates
    rec = session.solve(START, GOAL, 30.0)
    assert rec["valid"] and rec["status"] == "exact", rec
    assert obj.estimates > before  # EIT* asked for the estimate while it planned


def test_a_query_in_sight_is_solved_unseeded_under_the_euclidean_objective(trained_room):
    """Nothing to seed where the straight motion is valid: the planner then runs under the Euclidean objective,
    whose informed sampler samples directly (the seedable one's rejection sampler finds no sample in the informed
    set of a straight optimum)."""
    world, model = trained_room
    session = _first_solution(PlanSession(world, R, "bitstar", heuristic="fbnt-seed", model=model, objective="time"))
    session.planner.unseeded_objective.setCostThreshold(ob.Cost(math.inf))
    a, b = np.array([0.4, 0.4]), np.array([1.2, 0.6])
    rec = session.solve(a, b, 10.0)
    assert rec["valid"] and rec["status"] == "exact", rec
    assert session.planner.last_stats["seeds"] == 0 and session.planner.seeder.path is None
    assert not isinstance(session.planner.unseeded_objective, SeedableTravelTimeObjective)


@pytest.mark.parametrize("planner", ["aitstar"])
def test_planners_that_cannot_take_seeds_are_refused(trained_room, planner):
    from fbnt_ompl.core.errors import InputError

    world, model = trained_room
    with pytest.raises(InputError, match="fbnt-seed"):
        PlanSession(world, R, planner, heuristic="fbnt-seed", model=model)


def test_seed_spacing_reaches_the_seeder_and_thins_the_seeds(trained_room):
    """``seed_spacing`` (metres) sets the seeder's spacing, is logged as a setting, and a wider one hands out fewer
    seeds on the same query."""
    world, model = trained_room
    seeds = {}
    for spacing in (0.25, 1.0):
        session = _first_solution(PlanSession(world, R, "rrtstar", heuristic="fbnt-seed", model=model,
                                              objective="time", seed_spacing=spacing))
        assert session.planner.seeder.spacing == spacing
        assert session.planner.settings()["seed_spacing"] == f"{spacing:g}"
        rec = session.solve(START, GOAL, 30.0)
        assert rec["valid"], rec
        seeds[spacing] = session.planner.last_stats["seeds"]
    assert 0 < seeds[1.0] < seeds[0.25], seeds
