"""Path quality against FMM's time-optimal path, and T / optimum: checked against hand-computed paths."""

from __future__ import annotations

import numpy as np
import pytest

from fbnt_ompl.core.world import GridWorld
from fbnt_ompl.evaluate.quality import Reference, bound_ratio, path_quality, path_time
from fbnt_ompl.field.config import SpeedConfig
from fbnt_ompl.field.speed import target_speed

R = 0.1


@pytest.fixture(scope="module")
def walled_square() -> GridWorld:
    """4 x 4 m, 0.05 m cells, walls only along the border (one cell thick)."""
    occ = np.zeros((80, 80), bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return GridWorld(occ, 0.05, np.zeros(2), name="square")


def test_path_time_in_the_open_is_the_length(walled_square):
    speed = SpeedConfig()
    path = np.array([[1.0, 1.5], [3.0, 1.5], [3.0, 2.5]])  # 3 m, at least 0.95 m from every wall
    assert target_speed(walled_square.distance(path), R, speed).min() == pytest.approx(1.0)
    assert path_time(walled_square, R, speed, path) == pytest.approx(3.0, rel=1e-6)
    assert path_time(walled_square, R, speed, path[:1]) == 0.0


def test_path_time_along_a_wall_is_length_over_the_speed_there(walled_square):
    speed = SpeedConfig()
    y = 0.05 + R + 0.12  # clearance 0.12 m from the bottom wall's surface: inside the slow band (d_max 0.3 m)
    path = np.array([[1.0, y], [3.0, y]])
    d = walled_square.distance(path)
    assert d == pytest.approx([y - 0.05] * 2, abs=1e-6)
    s = target_speed(d[:1], R, speed)[0]  # the same speed all along
    assert 0.2 < s < 0.99
    assert path_time(walled_square, R, speed, path) == pytest.approx(2.0 / s, rel=1e-3)


def test_reference_and_ratios(walled_square):
    speed = SpeedConfig()
    q = np.array([[0.8, 0.8, 3.2, 3.1], [1.0, 3.0, 3.0, 1.2]])
    ref = Reference.build(walled_square, R, speed, q)
    straight = np.linalg.norm(q[:, 2:] - q[:, :2], axis=1)
    assert ref.geodesic == pytest.approx(straight, rel=0.03)
    assert ref.optimal_time == pytest.approx(straight, rel=0.05)  # open space: speed 1 nearly everywhere
    assert np.all(ref.fmm_time >= ref.optimal_time * 0.97)
    straight_paths = [np.stack([a[:2], a[2:]]) for a in q]
    detour = [np.array([a[:2], [a[0], a[3]], a[2:]]) for a in q]  # an L through the corner: longer
    good = path_quality(walled_square, R, speed, straight_paths, np.ones(2, bool), ref)
    bad = path_quality(walled_square, R, speed, detour, np.ones(2, bool), ref)
    assert good["queries"] == 2 and good["time_ratio"]["median"] == pytest.approx(1.0, abs=0.05)
    expect = np.median([path_time(walled_square, R, speed, p) for p in detour] / ref.fmm_time)
    assert bad["time_ratio"]["median"] == pytest.approx(expect) and expect > 1.2
    assert bad["length_ratio"]["median"] > 1.2
    none = path_quality(walled_square, R, speed, straight_paths, np.zeros(2, bool), ref)
    assert none["queries"] == 0 and none["time_ratio"]["median"] is None
    b = bound_ratio(0.9 * ref.optimal_time, ref)
    assert b["pairs"] == 2 and b["median"] == pytest.approx(0.9) and b["p95"] == pytest.approx(0.9)
