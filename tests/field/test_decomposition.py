import numpy as np
import pytest

from fbnt_ompl.errors import InputError
from fbnt_ompl.field.config import DecompositionConfig
from fbnt_ompl.field.decomposition import Decomposition
from fbnt_ompl.world import GridWorld


def test_boxes_inside_obstacles_are_dropped(world):
    dec = Decomposition.build(world, DecompositionConfig(subdomains=(4, 4), bounds="map", overlap=0.2))
    # the solid block covers [0, 1.2]^2; the box of grid cell (0, 0) is [-0.2, 1.2]^2 -> only obstacle/outside
    kept = {tuple(g) for g in dec.kept}
    assert (0, 0) not in kept
    assert len(kept) == 15


def test_candidates_match_brute_force_and_partition_of_unity(world):
    dec = Decomposition.build(world, DecompositionConfig(subdomains=(3, 4), bounds="map", overlap=0.3))
    rng = np.random.default_rng(1)
    x = rng.uniform(-0.2, 4.2, size=(3000, 2))
    idx, w, dw = dec.weights_np(x)
    assert idx.shape == (3000, 4)
    inside = np.all((x[:, None, :] > dec.box_lo[None]) & (x[:, None, :] < dec.box_hi[None]), axis=-1)  # [N, n_sub]
    for i in range(len(x)):
        found = {int(s) for s, ww in zip(idx[i], w[i]) if ww > 0}
        assert found == set(np.flatnonzero(inside[i]).tolist())
    cov = w.sum(1) > 0
    wn = w[cov] / w[cov].sum(1, keepdims=True)
    np.testing.assert_allclose(wn.sum(1), 1.0)
    # every free cell centre is covered
    free = world.cell_centres()[~world.occupied]
    assert dec.covers(free).all()


def test_target_width_and_free_bounds(world):
    dec = Decomposition.build(world, DecompositionConfig(subdomains=None, target_width=1.0, bounds="map"))
    assert dec.counts.tolist() == [4, 4]
    occ = np.ones((60, 60), bool)
    occ[10:30, 20:40] = False
    w2 = GridWorld(occupied=occ, resolution=0.1, origin=np.zeros(2))
    d2 = Decomposition.build(w2, DecompositionConfig(subdomains=(2, 2), bounds="free"))
    assert np.all(d2.lo >= [0.9 - 1e-9, 1.9 - 1e-9]) and np.all(d2.hi <= [3.1 + 1e-9, 4.1 + 1e-9])


def test_uncovered_free_space_is_an_error(world):
    with pytest.raises(InputError, match="uncovered"):
        Decomposition.build(world, DecompositionConfig(subdomains=(4, 4), bounds="map", min_free_fraction=0.9))


def test_all_obstacle_map_is_an_error():
    w = GridWorld(occupied=np.ones((10, 10), bool), resolution=0.1, origin=np.zeros(2))
    with pytest.raises(InputError, match="no subdomain"):
        Decomposition.build(w, DecompositionConfig(subdomains=(2, 2)))


def test_three_dimensional_candidates():
    occ = np.zeros((10, 10, 10), bool)
    w = GridWorld(occupied=occ, resolution=0.1, origin=np.zeros(3))
    dec = Decomposition.build(w, DecompositionConfig(subdomains=(2, 2, 2), bounds="map"))
    x = np.random.default_rng(0).uniform(0, 1, size=(500, 3))
    idx, wts, _ = dec.weights_np(x)
    assert idx.shape == (500, 8)
    assert (wts > 0).sum(1).max() <= 8 and (wts.sum(1) > 0).all()
