"""Shared fixtures: the real maps loaded once, tiny synthetic worlds, and helpers to find wall/free points.

The helpers are handed to tests as fixtures (``def test_x(box_world): w = box_world(...)``) rather than
imported, because ``conftest`` is not a unique module name (tests/field has its own).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from fbnt_ompl._ompl import ob, set_log_level
from fbnt_ompl.maps.registry import MAPS_DIR, load_map
from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.world import GridWorld

set_log_level("error")  # keep OMPL's per-solve Info lines out of the test output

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


# --- a small trained field (FBNT planner and objective tests) ------------------------------------

def _open_room() -> GridWorld:
    """4 x 3 m at 0.05 m with one 0.6 x 0.6 m box in the middle (walls only at the border)."""
    occ = np.zeros((80, 60), bool)
    occ[34:46, 24:36] = True
    return GridWorld(occupied=occ, resolution=0.05, origin=np.zeros(2), name="open_room")


def _walled_room() -> GridWorld:
    """The open room with a wall across x = 2 m (gap above y = 2.4 m): the field above does not know it."""
    w = _open_room()
    occ = w.occupied.copy()
    occ[38:42, :48] = True
    return GridWorld(occupied=occ, resolution=0.05, origin=np.zeros(2), name="walled_room")


def _small_field_config() -> FieldConfig:
    """2x2 subdomains, tiny SIRENs, a few seconds of training on two cores."""
    cfg = FieldConfig(robot_radius=0.1)
    cfg.decomposition.subdomains = (2, 2)
    cfg.decomposition.bounds = "map"
    cfg.model.fourier_features = 8
    cfg.model.hidden = (24, 24)
    cfg.model.embedding = 12
    cfg.train.epochs = 25
    cfg.train.pairs_per_epoch = 4000
    cfg.train.batch_size = 1000
    cfg.train.local_extent = 2.0
    cfg.train.seed = 0
    return cfg


@pytest.fixture(scope="session")
def walled_room_world() -> GridWorld:
    """:func:`_walled_room` as a fixture."""
    return _walled_room()


@pytest.fixture(scope="session")
def trained_room():
    """(world, model) of a field trained on :func:`_open_room`."""
    from fbnt_ompl.field.trainer import train

    torch.manual_seed(0)
    world = _open_room()
    model, _ = train(world, _small_field_config(), progress=False)
    return world, model


def small_baseline_config(method: str) -> FieldConfig:
    """A tiny ``ntfields`` / ``pntfields`` field (about 3k parameters, 16 Fourier features for P-NTFields) with
    the sampler and budget of :func:`_small_field_config`."""
    from fbnt_ompl.field.config import method_config

    cfg = method_config(method, parameters=3000)
    small = _small_field_config()
    cfg.robot_radius, cfg.decomposition, cfg.train = small.robot_radius, small.decomposition, small.train
    cfg.train.epochs = 8
    if method == "pntfields":
        cfg.single.fourier_features = 16
    else:
        cfg.train.progressive_start = 1.0
    return cfg


@pytest.fixture(scope="session")
def trained_baselines():
    """``{method: model}`` of tiny NTFields and P-NTFields fields trained on :func:`_open_room`."""
    from fbnt_ompl.field.trainer import train

    world = _open_room()
    return {m: train(world, small_baseline_config(m), progress=False)[0] for m in ("ntfields", "pntfields")}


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
