"""Fixtures of the field tests."""

import pytest
import torch

from fieldtest_helpers import empty_world, small_config, walls_world
from fbnt_ompl.world import GridWorld


@pytest.fixture(autouse=True)
def _seed_and_threads():
    torch.manual_seed(0)
    torch.set_num_threads(1)
    yield


@pytest.fixture
def world() -> GridWorld:
    return walls_world()


@pytest.fixture(scope="session")
def empty_field():
    """A field trained for constant speed on a 4 x 4 m map without obstacles (about 10 s)."""
    from fbnt_ompl.field.trainer import train

    torch.set_num_threads(1)
    cfg = small_config(epochs=40, pairs_per_epoch=8000, batch_size=1000, lr=5e-3, lr_final=5e-4,
                       near_fraction=0.0, inside_fraction=0.0, local_fraction=0.5, local_extent=2.0)
    cfg.robot_radius = 0.0
    cfg.speed.d_min, cfg.speed.d_max = 0.005, 0.02  # constant speed except a 2 cm band at the map border
    model, _ = train(empty_world(40), cfg, progress=False)
    return model
