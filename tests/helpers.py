"""Helpers shared by the tests: tiny synthetic worlds and field configs, and the committed trained fields.

Imported by name (``from helpers import walls_world``): ``tests/conftest.py`` makes pytest put ``tests/`` on
``sys.path``, so every test folder finds this module.

The trained fields that tests load from ``tests/fixtures/`` instead of training them are defined here by their
recipes (:data:`RECIPES`). A training's floating-point results differ between CPUs (vector units, BLAS kernels,
thread counts), so a test that counts solved queries on a field it trains itself holds only on the machine its
threshold was measured on. The tests that need a trained field load one of these checkpoints, trained once by
``scripts/fixture_fields.py``; training itself is tested by what training must do (``tests/train/test_training.py``).
``tests/test_fixture_fields.py`` checks that each committed checkpoint was made by its recipe here (same config,
same map).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from fbnt_ompl.field.config import FieldConfig, method_config
from fbnt_ompl.core.maps.floorplan import FloorPlanConfig, generate_floorplan
from fbnt_ompl.core.world import GridWorld

FIXTURES = Path(__file__).resolve().parent / "fixtures"
"""Folder of the committed checkpoints (``NAME.pt``)."""


def open_room() -> GridWorld:
    """4 x 3 m at 0.05 m with one 0.6 x 0.6 m box in the middle (walls only at the border)."""
    occ = np.zeros((80, 60), bool)
    occ[34:46, 24:36] = True
    return GridWorld(occupied=occ, resolution=0.05, origin=np.zeros(2), name="open_room")


def walled_room() -> GridWorld:
    """The open room with a wall across x = 2 m (gap above y = 2.4 m): a field of the open room does not know it."""
    w = open_room()
    occ = w.occupied.copy()
    occ[38:42, :48] = True
    return GridWorld(occupied=occ, resolution=0.05, origin=np.zeros(2), name="walled_room")


def empty_world(n: int = 40) -> GridWorld:
    """n x n cells at 0.1 m, no obstacles (the map border still counts as a wall)."""
    return GridWorld(occupied=np.zeros((n, n), bool), resolution=0.1, origin=np.zeros(2), name="empty")


def rooms_world() -> GridWorld:
    """A generated 40 m^2 plan with four rooms and a little clutter at 0.1 m."""
    return generate_floorplan(FloorPlanConfig(target_area=40.0, rooms=4, resolution=0.1, clutter=0.03, seed=3),
                              name="rooms")


def tiny_config(robot_radius: float, hidden: tuple = (16, 16), embedding: int = 8, **train) -> FieldConfig:
    """2x2 subdomains over the map, tiny SIRENs (8 Fourier features), the ``train`` settings given."""
    cfg = FieldConfig(robot_radius=robot_radius)
    cfg.decomposition.subdomains = (2, 2)
    cfg.decomposition.bounds = "map"
    cfg.model.fourier_features = 8
    cfg.model.hidden = tuple(hidden)
    cfg.model.embedding = embedding
    for k, v in train.items():  # a loss term's or mining's settings as a dict: td={"pairs": 200}
        if isinstance(v, dict):
            for name, value in v.items():
                setattr(getattr(cfg.train, k), name, value)
        else:
            setattr(cfg.train, k, v)
    return cfg


def small_field_config() -> FieldConfig:
    """A few seconds of training on two cores: 24-wide SIRENs, 12-dimensional embedding."""
    return tiny_config(0.1, (24, 24), 12, epochs=25, pairs_per_epoch=4000, batch_size=1000, local_extent=2.0, seed=0)


def small_baseline_config(method: str) -> FieldConfig:
    """A tiny ``ntfields`` / ``pntfields`` field (about 3k parameters, 16 Fourier features for P-NTFields) with
    the sampler and budget of :func:`small_field_config`."""
    cfg = method_config(method, parameters=3000)
    small = small_field_config()
    cfg.robot_radius, cfg.decomposition, cfg.train = small.robot_radius, small.decomposition, small.train
    cfg.train.epochs = 8
    if method == "pntfields":
        cfg.single.fourier_features = 16
    else:
        cfg.train.progressive_start = 1.0
    return cfg


def empty_field_config() -> FieldConfig:
    """Constant speed on :func:`empty_world` (except a 2 cm band at the map border), no robot radius."""
    cfg = tiny_config(0.0, epochs=40, pairs_per_epoch=8000, batch_size=1000, lr=5e-3, lr_final=5e-4,
                      near_fraction=0.0, inside_fraction=0.0, local_fraction=0.5, local_extent=2.0)
    cfg.speed.d_min, cfg.speed.d_max = 0.005, 0.02
    return cfg


def rooms_config() -> FieldConfig:
    """The default configuration with a budget for a test (60 short epochs, TD and mining on)."""
    cfg = FieldConfig(robot_radius=0.2)
    cfg.train.epochs = 60
    cfg.train.pairs_per_epoch = 8000
    cfg.train.batch_size = 2000
    cfg.train.td.pairs = 750
    cfg.train.mining.queries = 64
    cfg.train.mining.every = 5
    return cfg


def without_wall_normal(make: Callable[[], FieldConfig]) -> Callable[[], FieldConfig]:
    """Recipe ``make`` without the wall-normal term: the committed fixtures were trained before it became a default,
    and the thresholds of the tests that load them were measured on those fields."""
    def made() -> FieldConfig:
        cfg = make()
        cfg.train.wall_normal.weight = 0.0
        return cfg
    return made


RECIPES: dict[str, tuple[Callable[[], GridWorld], Callable[[], FieldConfig]]] = {
    "open_room_fbnt": (open_room, without_wall_normal(small_field_config)),
    "open_room_ntfields": (open_room, without_wall_normal(lambda: small_baseline_config("ntfields"))),
    "open_room_pntfields": (open_room, without_wall_normal(lambda: small_baseline_config("pntfields"))),
    "empty_field": (empty_world, without_wall_normal(empty_field_config)),
    "rooms_default": (rooms_world, without_wall_normal(rooms_config)),
}
"""Fixture name -> (world, config) it was trained with (``torch.manual_seed(0)``, one torch thread)."""


def fixture_path(name: str) -> Path:
    """Where the checkpoint of fixture ``name`` lies."""
    return FIXTURES / f"{name}.pt"


def load_fixture(name: str):
    """(world, model) of fixture ``name``; the checkpoint is checked against its recipe's world."""
    from fbnt_ompl.field.checkpoint import load_field

    make_world, make_config = RECIPES[name]
    world = make_world()
    return world, load_field(fixture_path(name), world, robot_radius=make_config().robot_radius)


# --- small worlds and configs of the field, train and descent tests --------------------------------------

def walls_world(name: str = "walls") -> GridWorld:
    """4 x 4 m at 0.1 m with a wall across x = 2 m (gap at the top) and an 8 x 8-cell solid block."""
    occ = np.zeros((40, 40), bool)
    occ[19:21, :28] = True  # wall with a gap at y > 2.8 m
    occ[:12, :12] = True  # solid block in the lower-left corner (3 x 3 subdomains: one box inside it)
    return GridWorld(occupied=occ, resolution=0.1, origin=np.zeros(2), name=name)


def small_config(**train) -> FieldConfig:
    """A small, fast field: 2x2 subdomains, tiny SIRENs, 3 short epochs (``train`` overrides)."""
    return tiny_config(0.1, **{"epochs": 3, "pairs_per_epoch": 1000, "batch_size": 500, "local_extent": 1.5, **train})
