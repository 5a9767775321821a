"""Tiny synthetic worlds and configs shared by the field tests (imported by name: pytest puts this folder on sys.path)."""

from __future__ import annotations

import numpy as np

from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.core.world import GridWorld
from fixture_fields import empty_world  # noqa: F401  (one definition of the empty map, shared with the fixtures)


def walls_world(name: str = "walls") -> GridWorld:
    """4 x 4 m at 0.1 m with a wall across x = 2 m (gap at the top) and an 8 x 8-cell solid block."""
    occ = np.zeros((40, 40), bool)
    occ[19:21, :28] = True  # wall with a gap at y > 2.8 m
    occ[:12, :12] = True  # solid block in the lower-left corner (3 x 3 subdomains: one box inside it)
    return GridWorld(occupied=occ, resolution=0.1, origin=np.zeros(2), name=name)


def small_config(**train) -> FieldConfig:
    """A small, fast field: 2x2 subdomains, tiny SIRENs."""
    cfg = FieldConfig(robot_radius=0.1)
    cfg.decomposition.subdomains = (2, 2)
    cfg.decomposition.bounds = "map"
    cfg.model.fourier_features = 8
    cfg.model.hidden = (16, 16)
    cfg.model.embedding = 8
    cfg.train.epochs = 3
    cfg.train.pairs_per_epoch = 1000
    cfg.train.batch_size = 500
    cfg.train.local_extent = 1.5
    for k, v in train.items():
        setattr(cfg.train, k, v)
    return cfg
