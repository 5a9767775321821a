"""Tiny synthetic worlds and configs shared by the field tests (imported by name: pytest puts this folder on sys.path)."""

from __future__ import annotations

import numpy as np

from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.core.world import GridWorld
from fixture_fields import empty_world, tiny_config  # noqa: F401  (empty_world: one definition, shared)


def walls_world(name: str = "walls") -> GridWorld:
    """4 x 4 m at 0.1 m with a wall across x = 2 m (gap at the top) and an 8 x 8-cell solid block."""
    occ = np.zeros((40, 40), bool)
    occ[19:21, :28] = True  # wall with a gap at y > 2.8 m
    occ[:12, :12] = True  # solid block in the lower-left corner (3 x 3 subdomains: one box inside it)
    return GridWorld(occupied=occ, resolution=0.1, origin=np.zeros(2), name=name)


def small_config(**train) -> FieldConfig:
    """A small, fast field: 2x2 subdomains, tiny SIRENs, 3 short epochs (``train`` overrides)."""
    return tiny_config(0.1, **{"epochs": 3, "pairs_per_epoch": 1000, "batch_size": 500, "local_extent": 1.5, **train})
