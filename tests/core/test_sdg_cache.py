"""Large grids keep their distance grid in the cache folder, keyed by the occupancy: the same values, read back."""

import numpy as np
import pytest

import fbnt_ompl.core.world as world_module
from fbnt_ompl.core.io import CACHE_ENV
from fbnt_ompl.core.world import GridWorld


def grid(seed: int = 0) -> GridWorld:
    occ = np.random.default_rng(seed).random((60, 50)) < 0.05
    return GridWorld(occ, 0.05, np.zeros(2), name="random")


@pytest.fixture
def small_threshold(monkeypatch, tmp_path):
    monkeypatch.setattr(world_module, "SDG_CACHE_CELLS", 100)
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    return tmp_path / "grids"


def test_a_cached_distance_grid_is_the_computed_one(small_threshold, monkeypatch):
    first = grid().signed_distance_grid  # computed and written
    files = list(small_threshold.glob("*.npy"))
    assert len(files) == 1
    calls = []
    monkeypatch.setattr(world_module.ndimage, "distance_transform_edt",
                        lambda *a, **k: calls.append(1) or (_ for _ in ()).throw(AssertionError("recomputed")))
    again = grid().signed_distance_grid  # read back, not computed
    assert calls == [] and again.dtype == np.float64 and np.array_equal(again, first)


def test_another_occupancy_gets_its_own_entry_and_a_damaged_one_is_recomputed(small_threshold):
    a, b = grid(0).signed_distance_grid, grid(1).signed_distance_grid
    assert len(list(small_threshold.glob("*.npy"))) == 2 and not np.array_equal(a, b)
    for f in small_threshold.glob("*.npy"):
        f.write_bytes(b"not a grid")
    assert np.array_equal(grid(0).signed_distance_grid, a)


def test_no_cache_when_the_folder_is_off_or_the_grid_is_small(monkeypatch, tmp_path):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    grid().signed_distance_grid  # 3,000 cells: below the threshold
    monkeypatch.setattr(world_module, "SDG_CACHE_CELLS", 100)
    monkeypatch.setenv(CACHE_ENV, "")
    ref = grid().signed_distance_grid
    assert not (tmp_path / "grids").exists()
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    assert np.array_equal(grid().signed_distance_grid, ref)
