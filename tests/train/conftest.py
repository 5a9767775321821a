"""Every test here starts from torch seed 0 with one torch thread (``seed_and_threads`` of tests/conftest.py)."""

import pytest


@pytest.fixture(autouse=True)
def _seed_and_threads(seed_and_threads):
    yield
