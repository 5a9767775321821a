"""Fixtures of the field tests."""

import pytest
import torch

from fieldtest_helpers import walls_world
from fixture_fields import load_fixture
from fbnt_ompl.core.world import GridWorld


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
    """A constant-speed field of a 4 x 4 m map without obstacles (fixture ``empty_field``, tests/fixture_fields.py)."""
    return load_fixture("empty_field")[1]
