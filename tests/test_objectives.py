"""The learned cost-to-go: its values are the field's T (or its hard-max metric form); AIT* and LazyPRM* call it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fbnt_ompl.objectives import FBNTCostToGo
from fbnt_ompl.ompl_setup import to_state
from fbnt_ompl.planning import PlanSession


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


@pytest.mark.parametrize("planner", ["aitstar", "lazyprmstar"])
def test_planners_call_the_heuristic(trained_room, planner):
    world, model = trained_room
    session = PlanSession(world, 0.1, planner, heuristic="fbnt", model=model)
    rec = session.solve([0.4, 0.4], [3.5, 2.5], 0.5)
    assert session.objective.calls["motion"] + session.objective.calls["cost_to_go"] > 0
    assert rec["valid"], rec.get("reason")


def test_bitstar_with_the_learned_heuristic_is_refused(trained_room):
    from fbnt_ompl.errors import InputError

    world, model = trained_room
    with pytest.raises(InputError, match="BITstar"):
        PlanSession(world, 0.1, "bitstar", heuristic="fbnt", model=model)
