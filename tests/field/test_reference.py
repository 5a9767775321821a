"""The field against references that do not come from the field's own code: closed forms and scikit-fmm.

* eq. 6 on hand-set embeddings, in the torch, numpy and compiled (numba) twins: the code's time generator is
  the paper's ``alpha * logsumexp(beta |Phi(qs) - Phi(qg)|)`` shifted by ``alpha log k`` so that T(q, q) = 0;
* the target speed S* = TSDF^2 (2 - TSDF)^2 at clearances where it is known by hand;
* trained fields' T against fast-marching travel times under the same speed model.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy import ndimage

from fbnt_ompl.field.config import DecompositionConfig, FieldConfig, SpeedConfig
from fbnt_ompl.field.decomposition import Decomposition
from fbnt_ompl.field.kernels.fbnt import _time_grads
from fbnt_ompl.field.fbnt import TimeField
from fbnt_ompl.field.speed import free_speed, max_speed, speed_floor, target_speed, tsdf
from fbnt_ompl.core.geodesic import travel_time
from fbnt_ompl.core.queries import sample_queries
from fbnt_ompl.core.world import GridWorld

ALPHA, BETA = 2.0, 0.5
LN3, LN2 = math.log(3.0), math.log(2.0)

# (Phi(qs), Phi(qg), T by hand) with k = 3, alpha = 2, beta = 0.5
EQ6_CASES = [
    ([0.3, -1.0, 2.0], [0.3, -1.0, 2.0], 0.0),  # same embedding: T = alpha (log 3 - log 3) = 0
    ([2 * LN3, 0.0, 0.0], [0.0, 0.0, 0.0], ALPHA * math.log(5 / 3)),  # z = (ln 3, 0, 0): log(3 + 1 + 1)
    ([1.0, 1.0 - 2 * LN2, 1.0 + 2 * LN2], [1.0, 1.0, 1.0], ALPHA * math.log(5 / 3)),  # z = (0, ln 2, ln 2)
    ([2000.0, 0.0, 0.0], [0.0, 0.0, 0.0], ALPHA * (1000.0 - LN3)),  # z = 1000: exp(1000) overflows unless shifted
]


@pytest.fixture(scope="module")
def head() -> TimeField:
    """A TimeField with k = 3, alpha = 2, beta = 0.5 (only its time head is used)."""
    world = GridWorld(occupied=np.zeros((10, 10), bool), resolution=0.1, origin=np.zeros(2), name="tiny")
    cfg = FieldConfig(robot_radius=0.1)
    cfg.model.alpha, cfg.model.beta, cfg.model.embedding = ALPHA, BETA, 3
    return TimeField(Decomposition.build(world, DecompositionConfig(subdomains=(1, 1), bounds="map")), cfg)


@pytest.mark.parametrize("ps, pg, expected", EQ6_CASES)
def test_eq6_on_hand_set_embeddings(head, ps, pg, expected):
    ps, pg = np.array([ps]), np.array([pg])
    t_torch = head.time_from_embeddings(torch.tensor(ps), torch.tensor(pg)).item()
    t_np = head.time_from_embeddings_np(ps, pg)[0]
    t_nb, _, _ = _time_grads(ps, np.zeros((1, 2, 3)), pg, np.zeros((1, 2, 3)), ALPHA, BETA, 1)
    for t in (t_torch, t_np, t_nb[0]):
        assert t == pytest.approx(expected, rel=1e-12, abs=1e-12)
    # symmetric by construction
    assert head.time_from_embeddings_np(pg, ps)[0] == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_eq6_gradient_by_hand():
    """dT/dPhi(qs)_j = alpha beta softmax_j(z) sign(Delta_j): with identity Jacobians these are the gradients."""
    ps, pg = np.array([[2 * LN3, 0.0, -2 * LN2]]), np.zeros((1, 3))  # z = (ln 3, 0, ln 2): weights 3, 1, 2 of 6
    eye = np.eye(3)[None]  # [1, d = 3, k = 3]
    t, gs, gg = _time_grads(ps, eye, pg, eye, ALPHA, BETA, 1)
    assert t[0] == pytest.approx(ALPHA * (math.log(6.0) - LN3))
    np.testing.assert_allclose(gs[0], [ALPHA * BETA * 3 / 6, 0.0, -ALPHA * BETA * 2 / 6], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(gg[0], -gs[0], rtol=1e-12)


R = 0.1
FLOOR = (1 / 15) ** 2 * (29 / 15) ** 2  # TSDF at the d_min = 0.02 m clip: 0.02 / 0.3 = 1/15


@pytest.mark.parametrize("d_obs, expected", [
    (0.25, 0.5625),  # clearance 0.15 m = d_max / 2: TSDF 0.5, S* = 0.25 * 1.5^2
    (0.175, 0.19140625),  # clearance 0.075 m: TSDF 0.25, S* = 0.0625 * 1.75^2
    (0.4, 1.0),  # clearance d_max: TSDF 1
    (2.0, 1.0),  # beyond d_max: clipped to 1
    (0.1, FLOOR),  # touching: clearance 0, clipped up to d_min
    (-0.5, FLOOR),  # inside an obstacle: the floor
])
def test_target_speed_at_known_clearance(d_obs, expected):
    cfg = SpeedConfig()
    assert (cfg.d_min, cfg.d_max, cfg.s_const) == (0.02, 0.3, 1.0)
    assert float(target_speed(np.array([d_obs]), R, cfg)[0]) == pytest.approx(expected, rel=1e-12)
    t = target_speed(torch.tensor([d_obs], dtype=torch.float64), R, cfg)
    assert isinstance(t, torch.Tensor) and float(t[0]) == pytest.approx(expected, rel=1e-12)


def test_speed_margin_scale_and_limits():
    cfg = SpeedConfig()
    assert speed_floor(cfg) == pytest.approx(FLOOR, rel=1e-12)
    assert free_speed(cfg) == 1.0 and max_speed(cfg) == 1.0
    half = SpeedConfig(s_const=0.5)  # TSDF = 0.5 / 0.3 * clearance: at most 0.5, free speed 0.5625
    assert float(tsdf(np.array([1.0]), R, half)[0]) == pytest.approx(0.5)
    assert free_speed(half) == pytest.approx(0.5625) and max_speed(half) == pytest.approx(0.5625)
    steep = SpeedConfig(s_const=2.0)  # TSDF 1 (the fastest) at clearance 0.15 m, 0 again at d_max
    assert float(target_speed(np.array([0.25]), R, steep)[0]) == pytest.approx(1.0)
    assert float(target_speed(np.array([0.4]), R, steep)[0]) == pytest.approx(0.0, abs=1e-12)


def _fmm_times(grid: GridWorld, speed: np.ndarray, blocked: np.ndarray, starts, goals) -> np.ndarray:
    """scikit-fmm travel time from each goal, read at its start by bilinear interpolation of the reached cells."""
    out = []
    for s, g in zip(starts, goals):
        t = travel_time(grid, g, speed, blocked)
        u = (np.asarray(s) - grid.origin) / grid.resolution - 0.5
        fin = np.isfinite(t)
        val = ndimage.map_coordinates(np.where(fin, t, 0.0), u[:, None], order=1)[0]
        w = ndimage.map_coordinates(fin.astype(float), u[:, None], order=1)[0]
        out.append(val / w)
    return np.array(out)


def test_constant_speed_field_against_fmm(empty_field):
    """The field tests' constant-speed field (4 x 4 m, no obstacles) against FMM under its own speed model."""
    cfg = empty_field.cfg
    world = GridWorld(occupied=np.zeros((40, 40), bool), resolution=0.1, origin=np.zeros(2), name="empty")
    speed = target_speed(world.signed_distance_grid, cfg.robot_radius, cfg.speed)
    q = np.random.default_rng(0).uniform(0.3, 3.7, size=(40, 4))
    ref = _fmm_times(world, speed, np.zeros((40, 40), bool), q[:, :2], q[:, 2:])
    t = empty_field.time_and_grad(q[:, :2], q[:, 2:])[0]
    rel = np.abs(t - ref) / ref
    # measured: median 3.9 %, 90th percentile 10.3 %
    assert np.median(rel) < 0.08, np.median(rel)
    assert np.quantile(rel, 0.9) < 0.2, np.quantile(rel, 0.9)


def test_room_field_against_fmm(trained_room):
    """The planner tests' tiny room field (a box in the middle, TSDF speed) against FMM on its planning grid.

    This field (5k parameters, 25 short epochs; the committed fixture) is coarse: median relative error 31 % (it
    over-estimates T) and correlation 0.82 with FMM over 40 seeded queries; fields of the same recipe trained with
    seeds 1-4: 23-33 % and 0.83-0.86.
    """
    world, model = trained_room
    grid = world.planning_grid(R)
    blocked = ~grid.robot_free_mask(R)
    speed = target_speed(grid.signed_distance_grid, R, model.cfg.speed)
    q = sample_queries(world, R, 40, seed=3)
    ref = _fmm_times(grid, speed, blocked, q[:, :2], q[:, 2:])
    t = model.time_and_grad(q[:, :2], q[:, 2:])[0]
    rel = np.abs(t - ref) / ref
    assert np.median(rel) < 0.45, np.median(rel)
    assert np.corrcoef(t, ref)[0, 1] > 0.7
