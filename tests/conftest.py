"""Shared fixtures: the real maps loaded once, tiny synthetic worlds, and helpers to find wall/free points.

The helpers are handed to tests as fixtures (``def test_x(box_world): w = box_world(...)``) rather than
imported, because ``conftest`` is not a unique module name (tests/field, tests/train and tests/sweep have their own).
Helpers that tests import by name are in ``tests/helpers.py``: pytest puts ``tests/`` on ``sys.path`` when it imports
this file (the rootdir-relative 'prepend' import mode), so a test in any folder finds them.
"""

from __future__ import annotations

import os
import tempfile

import numpy as np
import pytest
import torch

from fbnt_ompl.ompl import ob, set_log_level
from fbnt_ompl.core.maps.registry import MAPS_DIR, load_map
from fbnt_ompl.core.world import GridWorld
from helpers import load_fixture, walled_room, walls_world

set_log_level("error")  # keep OMPL's per-solve Info lines out of the test output
os.environ["FBNT_OMPL_CACHE"] = tempfile.mkdtemp(prefix="fbnt_ompl_cache.")  # checkpoints' numpy copies (and the
# CLI's subprocesses') in a folder of this run, not the user's cache

SCEN_32 = MAPS_DIR / "movingai" / "room-32-32-4-random-1.scen"
"""The first Moving AI scenario file of room-32-32-4 (341 scenarios)."""


@pytest.fixture(scope="session")
def small_house() -> GridWorld:
    """The shipped AWS small house map (500 x 500 cells of 0.05 m). Do not mutate."""
    return load_map("small_house")


@pytest.fixture(scope="session")
def room32() -> GridWorld:
    """The shipped Moving AI room-32-32-4 map with 1 m cells. Do not mutate."""
    return load_map("room-32-32-4", cell_size=1.0)


def _box_world(nx: int = 40, ny: int = 30, resolution: float = 0.1, origin=(-1.0, 2.0)) -> GridWorld:
    """A free rectangle with one vertical wall (cells ix 18..21, iy 0..19) rising from the lower border."""
    occ = np.zeros((nx, ny), bool)
    occ[18:22, :20] = True
    return GridWorld(occ, resolution, np.array(origin, float), name="box")


def _cell_centre(world: GridWorld, idx) -> np.ndarray:
    """Metric centre of the cell with integer index ``idx``."""
    return world.origin + (np.asarray(idx, float) + 0.5) * world.resolution


def _deep_wall_cell(world: GridWorld, depth: float = 0.1) -> np.ndarray:
    """Index of a cell whose centre is more than ``depth`` metres inside an obstacle (deterministic)."""
    idx = np.argwhere(world.signed_distance_grid < -depth)
    assert len(idx), "map has no obstacle that deep"
    return idx[len(idx) // 2]


def _open_free_cell(world: GridWorld, clearance: float = 0.5) -> np.ndarray:
    """Index of a cell whose centre is more than ``clearance`` metres from any obstacle (deterministic)."""
    idx = np.argwhere(world.signed_distance_grid > clearance)
    assert len(idx), "map has no cell that open"
    return idx[len(idx) // 2]


def _segment_through_wall(world: GridWorld, free_margin: float = 0.4, wall_depth: float = 0.1):
    """Two cell centres ``a``, ``b`` on one grid row, both well clear, with a deep-wall cell between them."""
    sd = world.signed_distance_grid
    for iy in range(0, sd.shape[1], 3):
        row = sd[:, iy]
        for ix in np.flatnonzero(row < -wall_depth):
            left = np.flatnonzero(row[:ix] > free_margin)
            right = np.flatnonzero(row[ix + 1 :] > free_margin)
            if len(left) and len(right):
                a = _cell_centre(world, (left[-1], iy))
                b = _cell_centre(world, (ix + 1 + right[0], iy))
                return a, b, _cell_centre(world, (ix, iy))
    raise AssertionError("no straight segment through a wall found")


@pytest.fixture(scope="session")
def scen32():
    """Path of :data:`SCEN_32`."""
    return SCEN_32


@pytest.fixture(scope="session")
def box_world():
    """:func:`_box_world`: a small synthetic world with one wall."""
    return _box_world


@pytest.fixture(scope="session")
def cell_centre():
    """:func:`_cell_centre`."""
    return _cell_centre


@pytest.fixture(scope="session")
def deep_wall_cell():
    """:func:`_deep_wall_cell`."""
    return _deep_wall_cell


@pytest.fixture(scope="session")
def open_free_cell():
    """:func:`_open_free_cell`."""
    return _open_free_cell


@pytest.fixture(scope="session")
def segment_through_wall():
    """:func:`_segment_through_wall`."""
    return _segment_through_wall


# --- small trained fields (FBNT planner, baseline and objective tests) ----------------------------
# Loaded from checkpoints committed under tests/fixtures/ (recipes and the command that makes them:
# tests/helpers.py; made by scripts/fixture_fields.py), so that the counts the tests assert do not depend on this
# machine's training.

@pytest.fixture(scope="session")
def walled_room_world() -> GridWorld:
    """:func:`helpers.walled_room`: the open room with a wall the open room's field does not know."""
    return walled_room()


@pytest.fixture(scope="session")
def empty_field():
    """A constant-speed field of a 4 x 4 m map without obstacles (fixture ``empty_field``)."""
    return load_fixture("empty_field")[1]


@pytest.fixture(scope="session")
def trained_room():
    """(world, model): the open room (4 x 3 m, one box) and its tiny FB-NTFields field (fixture ``open_room_fbnt``)."""
    return load_fixture("open_room_fbnt")


@pytest.fixture(scope="session")
def trained_baselines():
    """``{method: model}`` of tiny NTFields and P-NTFields fields of the open room (about 3k parameters each)."""
    return {m: load_fixture(f"open_room_{m}")[1] for m in ("ntfields", "pntfields")}


# --- the field, train and descent tests ---------------------------------------------------------------------

@pytest.fixture
def seed_and_threads():
    """Torch seed 0 and one torch thread before the test: autouse in tests/field and tests/train, and asked for by
    ``pytestmark`` in the field tests of other folders (the descent, range report and train command tests)."""
    torch.manual_seed(0)
    torch.set_num_threads(1)
    yield


@pytest.fixture
def world() -> GridWorld:
    """:func:`helpers.walls_world`: 4 x 4 m with a wall across x = 2 m and a solid block (a fresh one per test)."""
    return walls_world()


class CountingCondition:
    """An OMPL termination condition from a Python function: False for the first ``fire_at - 1`` calls."""

    def __init__(self, fire_at: int):
        self.fire_at = fire_at
        self.calls = 0
        self.ptc = ob.PlannerTerminationCondition(ob.PlannerTerminationConditionFn(self))

    def __call__(self) -> bool:
        self.calls += 1
        return self.calls >= self.fire_at


@pytest.fixture
def counting_condition():
    """:class:`CountingCondition`: ``counting_condition(n).ptc`` says stop from its ``n``-th poll on."""
    return CountingCondition
