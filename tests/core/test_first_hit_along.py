"""The polyline test of the collision model: the same answer as the grid test of every densified point."""

import numpy as np
import pytest

from fbnt_ompl.core.collision import CollisionModel
from fbnt_ompl.core.paths import densify
from fbnt_ompl.core.world import GridWorld


def random_world(seed: int, dim: int) -> GridWorld:
    rng = np.random.default_rng(seed)
    shape = (60, 50) if dim == 2 else (24, 20, 16)
    occ = rng.random(shape) < 0.03
    occ = occ | np.roll(occ, 1, axis=0) | np.roll(occ, 1, axis=1)  # blobs of a few cells
    return GridWorld(occ, 0.05 if dim == 2 else 0.1, np.zeros(dim), name=f"random{seed}")


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("seed", range(4))
def test_first_hit_along_is_first_hit_of_the_densified_points(seed, dim):
    world = random_world(seed, dim)
    rng = np.random.default_rng(100 + seed)
    outcomes = set()
    for radius in (0.05, 0.12, 0.3):
        cm = CollisionModel(world, radius)
        step = min(radius / 4, world.resolution / 2)
        for _ in range(40):
            n = int(rng.integers(1, 6))
            span = rng.choice([0.1, 1.0])  # short paths are often free, long ones hit
            path = world.lo + (rng.random(dim) * (1 - span) + span * rng.random((n, dim))) * (world.hi - world.lo)
            want = cm.first_hit(densify(path, step)[1:]) if n > 1 else -1
            assert cm.first_hit_along(path, step) == want
            outcomes.add(want < 0)
    assert outcomes == {True, False}  # free paths and paths that hit


def test_first_hit_along_skips_only_points_the_distance_proves_free():
    # an open room: the skip decides most points, and a path into the wall is still caught at the same point
    occ = np.zeros((80, 80), bool)
    occ[40:44, 10:70] = True
    world = GridWorld(occ, 0.05, np.zeros(2), name="wall")
    cm = CollisionModel(world, 0.2)
    path = np.array([[1.0, 1.0], [1.0, 3.5], [2.1, 3.5]])  # the last motion runs into the wall at x = 2.0
    pts = densify(path, 0.025)[1:]
    assert cm.first_hit_along(path, 0.025) == cm.first_hit(pts) > 0
    assert cm.first_hit_along(path[:2], 0.025) == -1

