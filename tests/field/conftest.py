"""Fixtures of the field tests."""

import pytest
import torch

from fieldtest_helpers import walls_world
from fbnt_ompl.world import GridWorld


@pytest.fixture(autouse=True)
def _seed_and_threads():
    torch.manual_seed(0)
    torch.set_num_threads(1)
    yield


@pytest.fixture
def world() -> GridWorld:
    return walls_world()
