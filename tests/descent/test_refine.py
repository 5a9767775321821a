"""Path refinement under the travel-time objective: hand-made paths on small synthetic maps."""

from __future__ import annotations

import numpy as np
import pytest

from fbnt_ompl.core.paths import path_length
from fbnt_ompl.core.sdf import _clearance, _clearance_2d, inverse_speed_grad, world_grid
from fbnt_ompl.core.validate import Validator
from fbnt_ompl.core.world import GridWorld
from fbnt_ompl.descent.refine import PathRefiner, _resample
from fbnt_ompl.evaluate.quality import path_time
from fbnt_ompl.field.config import SpeedConfig

R = 0.1


@pytest.fixture(scope="module")
def pillar_room() -> GridWorld:
    """6 x 4 m, 0.05 m cells, border walls and a 1 x 1 m pillar in the middle (x 2.5-3.5, y 1.5-2.5)."""
    occ = np.zeros((120, 80), bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[50:70, 30:50] = True
    return GridWorld(occ, 0.05, np.zeros(2), name="pillar")


@pytest.fixture(scope="module")
def refiner(pillar_room) -> PathRefiner:
    return PathRefiner.from_world(pillar_room, R, SpeedConfig())


def test_two_d_interpolation_is_the_general_one(pillar_room):
    args = world_grid(pillar_room)
    g1, g2 = np.empty(2), np.empty(2)
    for x in np.random.default_rng(0).uniform(-1.0, 7.0, (500, 2)):  # inside the grid and beyond its edges
        assert _clearance_2d(x, *args, g1) == _clearance(x, *args, g2)
        assert np.array_equal(g1, g2)


def test_inverse_speed_derivative_matches_finite_differences():
    cfg = SpeedConfig()
    for c in (0.03, 0.1, 0.2, 0.29):
        w, dw = inverse_speed_grad(c, cfg.d_min, cfg.d_max, cfg.s_const)
        h = 1e-6
        fd = (inverse_speed_grad(c + h, cfg.d_min, cfg.d_max, cfg.s_const)[0]
              - inverse_speed_grad(c - h, cfg.d_min, cfg.d_max, cfg.s_const)[0]) / (2 * h)
        assert dw == pytest.approx(fd, rel=1e-4) and dw < 0
    assert inverse_speed_grad(0.5, cfg.d_min, cfg.d_max, cfg.s_const) == (1.0, 0.0)  # free space: speed 1, flat


def test_resample_keeps_the_ends_and_the_spacing():
    p = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.35]])
    x = _resample(p, 0.1)
    assert np.array_equal(x[0], p[0]) and np.array_equal(x[-1], p[-1])
    assert np.linalg.norm(np.diff(x, axis=0), axis=1).max() <= 0.1 + 1e-9
    assert path_length(x) == pytest.approx(1.35, abs=0.05)  # the corner is cut by at most a spacing


def test_wall_hugging_path_is_pulled_off_the_wall(pillar_room, refiner):
    """A path creeping along the bottom wall at 0.04 m clearance becomes a faster one in the open."""
    speed = SpeedConfig()
    y = 0.05 + R + 0.04
    hug = np.array([[0.5, 1.0], [0.5, y], [5.5, y], [5.5, 1.0]])
    v = Validator(pillar_room, R)
    assert v(hug).valid
    out = refiner.refine(hug, lambda p: v(p).valid)
    assert v(out).valid
    t_hug, t_out = path_time(pillar_room, R, speed, hug), path_time(pillar_room, R, speed, out)
    assert t_out < 0.5 * t_hug  # the wall band is 10x slower than the open
    assert t_out == pytest.approx(refiner.time(out), rel=1e-6)
    straight = path_time(pillar_room, R, speed, np.array([[0.5, 1.0], [5.5, 1.0]]))
    assert t_out == pytest.approx(straight, rel=0.02)  # the sight line at y = 1 m is open and as fast as any path


def test_detour_round_the_pillar_is_shortened_but_kept_round_it(pillar_room, refiner):
    """From left to right of the pillar via a wide loop: the refined path is shorter, still goes round the pillar
    (it is valid) and keeps off it."""
    loop = np.array([[1.5, 2.0], [1.5, 3.6], [4.5, 3.6], [4.5, 2.0]])
    v = Validator(pillar_room, R)
    assert v(loop).valid
    out = refiner.refine(loop, lambda p: v(p).valid)
    verdict = v(out)
    assert verdict.valid
    assert path_length(out) < path_length(loop) - 0.5
    assert refiner.time(out) < refiner.time(loop)
    assert verdict.min_clearance >= refiner.limit - R - 1e-3  # the margin is kept


def test_a_refinement_the_check_refuses_is_not_returned(pillar_room, refiner):
    loop = np.array([[1.5, 2.0], [1.5, 3.6], [4.5, 3.6], [4.5, 2.0]])
    assert refiner.refine(loop, lambda p: False) is loop
    straight = np.array([[0.5, 1.0], [5.5, 1.0]])
    assert refiner.refine(straight, lambda p: True) is straight  # nothing faster to find: the path itself


def test_staged_band_is_as_fast_as_the_one_stage_band(pillar_room, refiner):
    """The coarse-to-fine band (the default stages) reaches the one-stage band's travel time to within 1 % on the
    wall-hugging path and the loop round the pillar, with fewer iterations."""
    assert refiner.stages and sum(i for _, i in refiner.stages) < refiner.iterations
    y = 0.05 + R + 0.04
    for path in (np.array([[0.5, 1.0], [0.5, y], [5.5, y], [5.5, 1.0]]),
                 np.array([[1.5, 2.0], [1.5, 3.6], [4.5, 3.6], [4.5, 2.0]])):
        short = refiner.shortcut(path)
        staged, single = refiner.relax(short), refiner.relax(short, ())
        assert refiner.time(staged) <= 1.01 * refiner.time(single)
        assert refiner.time(staged) <= refiner.time(short)


def test_a_staged_path_the_check_refuses_falls_back_to_the_one_stage_band(pillar_room, refiner):
    """When the check refuses the staged band's path, the one-stage band's is tried before the shortcut path."""
    loop = np.array([[1.5, 2.0], [1.5, 3.6], [4.5, 3.6], [4.5, 2.0]])
    seen = []

    def check(p):
        seen.append(p)
        return len(seen) > 1  # refuses the first candidate only

    out = refiner.refine(loop, check)
    short = refiner.shortcut(loop)
    assert np.array_equal(seen[0], refiner.relax(short))  # the staged path was asked first
    assert np.array_equal(out, refiner.relax(short, ()))  # then the one-stage band's, which is faster than short
    assert refiner.time(out) < refiner.time(short)
    one_stage = PathRefiner(refiner.args, refiner.step, refiner.limit, stages=())
    assert np.array_equal(one_stage.refine(loop, lambda p: True), out)  # stages=(): the one-stage band alone


def test_no_band_where_the_shortcut_reaches_the_lower_bound(pillar_room, refiner, monkeypatch):
    """A dog-leg across the open middle of the room shortcuts to its straight line at the top speed: no path is
    faster, so the band is not run; with the bound off it runs and finds nothing faster."""
    path = np.array([[0.6, 1.0], [2.0, 1.3], [5.4, 1.0]])
    short = refiner.shortcut(path)
    assert len(short) == 2 and refiner.time(short) <= 1.001 * path_length(short)  # the sight line in the open
    runs = []
    monkeypatch.setattr(PathRefiner, "relax", lambda self, p, stages=None: runs.append(p) or p)
    out = refiner.refine(path, lambda p: True)
    assert np.array_equal(out, short) and runs == []
    off = PathRefiner(refiner.args, refiner.step, refiner.limit, bound_slack=0.0)
    assert np.array_equal(off.refine(path, lambda p: True), short) and len(runs) >= 1
