import dataclasses
import math

import numpy as np
import pytest

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.config import DecompositionConfig
from fbnt_ompl.field.decomposition import Decomposition
from fbnt_ompl.core.world import GridWorld


def test_boxes_inside_obstacles_are_dropped(world):
    dec = Decomposition.build(world, DecompositionConfig(subdomains=(4, 4), bounds="map", overlap=0.2))
    # the solid block covers [0, 1.2]^2; the box of grid cell (0, 0) is [-0.2, 1.2]^2 -> only obstacle/outside
    kept = {tuple(g) for g in dec.kept}
    assert (0, 0) not in kept
    assert len(kept) == 15


def _hand_window(x, centre, half, sigma, power) -> float:
    """The Gaussian window of one box at one point, axis by axis in plain Python (the windows module's formula)."""
    g1 = math.exp(-0.5 / sigma**2)
    w = 1.0
    for xa, ca, ha in zip(x, centre, half):
        u = (xa - ca) / ha
        if abs(u) >= 1:
            return 0.0
        w *= ((math.exp(-0.5 * u * u / sigma**2) - g1) / (1 - g1)) ** power
    return w


def test_candidates_match_brute_force_and_hand_windows(world):
    dec = Decomposition.build(world, DecompositionConfig(subdomains=(3, 4), bounds="map", overlap=0.3))
    rng = np.random.default_rng(1)
    x = rng.uniform(-0.2, 4.2, size=(3000, 2))
    idx, w, dw = dec.weights_np(x)
    assert idx.shape == (3000, 4)
    inside = np.all((x[:, None, :] > dec.box_lo[None]) & (x[:, None, :] < dec.box_hi[None]), axis=-1)  # [N, n_sub]
    for i in range(len(x)):
        found = {int(s) for s, ww in zip(idx[i], w[i]) if ww > 0}
        assert found == set(np.flatnonzero(inside[i]).tolist())
    # raw windows and their gradients against a hand computation over every kept box (4 x 4 m in 3 x 4 cells,
    # boxes widened by 0.3 cell on each side: half-widths 1.067 x 0.8 m)
    assert dec.window == "gaussian" and (dec.sigma, dec.power) == (0.5, 2.0)
    np.testing.assert_allclose(dec.half[0], [0.8 * 4 / 3, 0.8])
    eps = 1e-6
    for i in range(0, len(x), 15):
        dense = np.zeros(dec.n_sub)
        np.add.at(dense, idx[i], w[i])
        hand = [_hand_window(x[i], c, h, 0.5, 2.0) for c, h in zip(dec.centres, dec.half)]
        np.testing.assert_allclose(dense, hand, rtol=1e-12, atol=1e-15)
        for k, s in enumerate(idx[i]):
            if w[i, k] > 0:
                c, h = dec.centres[s], dec.half[s]
                fd = [(_hand_window(x[i] + e, c, h, 0.5, 2.0) - _hand_window(x[i] - e, c, h, 0.5, 2.0)) / (2 * eps)
                      for e in np.eye(2) * eps]
                np.testing.assert_allclose(dw[i, k], fd, atol=1e-6)
    # every box's own window is exactly 1 at its centre
    idx_c, w_c, _ = dec.weights_np(dec.centres)
    own = np.array([w_c[s][idx_c[s] == s].sum() for s in range(dec.n_sub)])
    np.testing.assert_allclose(own, 1.0, rtol=1e-12)
    # every free cell centre has a positive raw window (the kept boxes cover the free space)
    free = world.cell_centres()[~world.occupied]
    _, w_free, _ = dec.weights_np(free)
    assert (w_free.max(1) > 0).all() and dec.covers(free).all()


def test_target_width_and_free_bounds(world):
    dec = Decomposition.build(world, DecompositionConfig(subdomains=None, target_width=1.0, bounds="map"))
    assert dec.counts.tolist() == [4, 4]
    occ = np.ones((60, 60), bool)
    occ[10:30, 20:40] = False
    w2 = GridWorld(occupied=occ, resolution=0.1, origin=np.zeros(2))
    d2 = Decomposition.build(w2, DecompositionConfig(subdomains=(2, 2), bounds="free"))
    assert np.all(d2.lo >= [0.9 - 1e-9, 1.9 - 1e-9]) and np.all(d2.hi <= [3.1 + 1e-9, 4.1 + 1e-9])


def test_uncovered_free_space_is_an_error(world):
    dec = Decomposition.build(world, DecompositionConfig(subdomains=(4, 4), bounds="map"))
    inner = np.all(dec.kept == [1, 1], axis=1)  # an inner box, free in its core cell
    lost = dataclasses.replace(dec, kept=dec.kept[~inner])  # lost: the invariant check names the uncovered cells
    with pytest.raises(InputError, match="uncovered"):
        lost.check(world)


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


@pytest.mark.parametrize("window,power,dim", [("gaussian", 2.0, 2), ("cosine", 1.0, 2), ("gaussian", 2.0, 3)])
def test_compiled_window_sum_equals_the_weights_summed(world, window, power, dim):
    """``window_sum_np`` (compiled) is the sum of :meth:`weights_np`'s windows, on and off the map, with dropped
    boxes; ``covers`` is where it is positive."""
    if dim == 2:
        w = world
        cfg = DecompositionConfig(subdomains=(4, 4), bounds="map", overlap=0.2, window=window, window_power=power)
    else:
        occ = np.zeros((12, 10, 8), bool)
        occ[:6, :5, :] = True  # a solid corner: some boxes are dropped
        w = GridWorld(occupied=occ, resolution=0.1, origin=np.zeros(3))
        cfg = DecompositionConfig(subdomains=(3, 3, 2), bounds="map", overlap=0.3, window=window, window_power=power)
    dec = Decomposition.build(w, cfg)
    assert len(dec.kept) < int(np.prod(dec.counts))
    rng = np.random.default_rng(2)
    x = rng.uniform(np.array(w.lo) - 0.3, np.array(w.hi) + 0.3, size=(4000, dim))
    want = dec.weights_np(x)[1].sum(1)
    got = dec.window_sum_np(x)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-15)  # exp of numpy and libm: last bits
    assert np.array_equal(dec.covers(x), want > 0) and 0 < (want > 0).mean() < 1
