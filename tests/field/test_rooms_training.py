"""A seeded training on a small generated plan with a few rooms: success in every range bin clears a floor."""

import numpy as np
import pytest
import torch

from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.field.descent import DEFAULT_FOLLOW, DEFAULT_GUARD
from fbnt_ompl.field.report import success_rate
from fbnt_ompl.field.trainer import train
from fbnt_ompl.fmm import geodesic_lengths
from fbnt_ompl.maps.floorplan import FloorPlanConfig, generate_floorplan
from fbnt_ompl.queries import sample_queries
from fbnt_ompl.validate import Validator


@pytest.fixture(scope="module")
def rooms_and_field():
    torch.manual_seed(0)
    torch.set_num_threads(1)
    world = generate_floorplan(FloorPlanConfig(target_area=40.0, rooms=4, resolution=0.1, clutter=0.03, seed=3),
                               name="rooms")
    cfg = FieldConfig(robot_radius=0.2)  # the defaults, with a budget for a test
    cfg.train.epochs = 60
    cfg.train.pairs_per_epoch = 8000
    cfg.train.batch_size = 2000
    cfg.train.td_pairs = 750
    cfg.train.mine_queries = 64
    cfg.train.mine_every = 5
    model, _ = train(world, cfg, progress=False)
    return world, model


def test_success_clears_a_floor_in_every_range_bin(rooms_and_field):
    world, model = rooms_and_field
    r = model.cfg.robot_radius
    v = Validator(world, r)
    q = sample_queries(world, r, 60, seed=0, collision=v.collision)
    lengths = geodesic_lengths(world, r, q[:, :2], q[:, 2:])
    s = success_rate(model, world, validator=v, queries=q, lengths=lengths, guard=DEFAULT_GUARD, fallback=True,
                     follow=DEFAULT_FOLLOW)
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
    off = success_rate(model, world, validator=v, queries=q, guard=DEFAULT_GUARD, fallback=True, follow=0)
    on = success_rate(model, world, validator=v, queries=q, guard=DEFAULT_GUARD, fallback=True, follow=DEFAULT_FOLLOW)
    assert on["solved"] >= off["solved"]
    assert np.all(np.array(on["ok"]) >= np.array(off["ok"]))  # following only starts where the descent stalled
