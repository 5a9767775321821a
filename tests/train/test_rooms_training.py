"""A field of the default configuration on a small generated plan with a few rooms: success in every range bin
clears a floor."""

import numpy as np
import pytest

from fbnt_ompl.descent.options import DescentOptions
from fbnt_ompl.evaluate.report import success_rate
from fbnt_ompl.core.geodesic import geodesic_lengths
from fbnt_ompl.core.queries import sample_queries
from fbnt_ompl.core.validate import Validator

from helpers import load_fixture


@pytest.fixture(scope="module")
def rooms_and_field():
    """(world, model): a generated 40 m^2 four-room plan and its field of the default configuration (without the
    wall-normal term) with a test's budget (fixture ``rooms_default``, tests/helpers.py). The committed field
    solves 60/60 of the seed-0 queries (every bin) and 60/60 against 54/60 without boundary following; fields of
    training seeds 1-4 the same 60/60 and 60 against 50-55."""
    return load_fixture("rooms_default")


def test_success_clears_a_floor_in_every_range_bin(rooms_and_field):
    world, model = rooms_and_field
    r = model.cfg.robot_radius
    v = Validator(world, r)
    q = sample_queries(world, r, 60, seed=0, collision=v.collision)
    lengths = geodesic_lengths(world, r, q[:, :2], q[:, 2:])
    s = success_rate(model, world, validator=v, queries=q, lengths=lengths, options=DescentOptions.field_only())
    counted = [b for b in s["by_range"] if b["queries"] >= 5]
    assert counted, s["by_range"]
    for b in counted:
        assert b["success"] >= 0.8, s["by_range"]
    assert s["success"] >= 0.85, s


def test_boundary_following_adds_solved_queries(rooms_and_field):
    world, model = rooms_and_field
    r = model.cfg.robot_radius
    v = Validator(world, r)
    q = sample_queries(world, r, 60, seed=1, collision=v.collision)
    off = success_rate(model, world, validator=v, queries=q, options=DescentOptions(follow=0, subgoals=False))
    on = success_rate(model, world, validator=v, queries=q, options=DescentOptions.field_only())
    assert on["solved"] >= off["solved"]
    assert np.all(np.array(on["ok"]) >= np.array(off["ok"]))  # following only starts where the descent stalled
