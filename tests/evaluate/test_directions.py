"""The direction report (fbnt_ompl.evaluate.directions) on a committed fixture field: a field trained without a
wall heads the wrong way behind it, and the right way where nothing changed."""

from __future__ import annotations

import pytest

from fbnt_ompl.evaluate.directions import direction_agreement
from helpers import load_fixture, walled_room


@pytest.fixture(scope="module")
def open_room_field():
    return load_fixture("open_room_fbnt")


def test_a_field_without_the_wall_points_through_it(open_room_field):
    world, model = open_room_field
    same = direction_agreement(model, world, goals=6, points=100, seed=0)
    walled = direction_agreement(model, walled_room(), goals=6, points=100, seed=0)
    assert same["bins"][0]["cos_median"] > 0.8  # measured 0.90
    far = walled["bins"][1]  # 6-12 s: the points whose optimal path goes round the wall
    assert far["points"] >= 20 and far["wrong"] > 0.6 and far["reversed"] > 0.5  # measured 0.86, 0.86
    for b in walled["bins"]:
        assert b["interior"]["points"] + b["seam"]["points"] == b["points"] == b["free"]["points"] + b["slow"]["points"]
    assert sum(b["points"] for b in walled["bins"]) == walled["points"] and walled["goals"] == 6
