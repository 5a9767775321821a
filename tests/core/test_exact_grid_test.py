"""The exact grid test of the planners' checks against FCL: never passes a point FCL finds in collision, and
disagrees with it only within a hair of contact."""

from __future__ import annotations

import numpy as np
import pytest

from fbnt_ompl.core.collision import EXACT_MARGIN, CollisionModel
from fbnt_ompl.core.world import GridWorld


def _random_world(rng, dim: int) -> GridWorld:
    shape = (24, 18) if dim == 2 else (12, 10, 8)
    occ = rng.random(shape) < 0.12
    return GridWorld(occupied=occ, resolution=0.1 if dim == 2 else 0.2, origin=rng.uniform(-2, 2, dim))


def _exact_distance(world: GridWorld, p: np.ndarray) -> float:
    """Distance from ``p`` to the nearest occupied cell's box or the border, by brute force over every cell."""
    idx = np.argwhere(world.occupied)
    lo = world.origin + idx * world.resolution
    gap = np.maximum(np.maximum(lo - p, 0), p - (lo + world.resolution))
    border = min((p - world.lo).min(), (world.hi - p).min())
    return float(min(np.sqrt((gap ** 2).sum(1)).min(initial=np.inf), border))


@pytest.mark.parametrize("dim, seed", [(2, 0), (2, 1), (3, 2)])
def test_the_grid_test_agrees_with_fcl_but_within_a_hair_of_contact(dim, seed):
    rng = np.random.default_rng(seed)
    world = _random_world(rng, dim)
    r = 0.15 if dim == 2 else 0.25
    model = CollisionModel(world, r)
    points = rng.uniform(world.lo, world.hi, size=(400, dim))
    # points exactly at the contact distance of a cell corner or face, where rounding decides
    corners = world.origin + np.argwhere(world.occupied)[:40] * world.resolution
    points = np.vstack([points, corners - r * np.eye(dim)[0]])
    hits = np.array([model.first_hit(p[None]) == 0 for p in points])
    fcl = np.array([model.in_collision(p) for p in points])
    assert hits.any() and (~hits).any()
    assert not np.any(~hits & fcl), "the grid test passed a point FCL finds in collision"
    for p in points[hits & ~fcl]:  # stricter only where the robot all but touches
        assert abs(_exact_distance(world, p) - r) < 1e-6
    exact = np.array([_exact_distance(world, p) for p in points])
    far = np.abs(exact - r) > 1e-6
    assert np.array_equal(hits[far], exact[far] < r + EXACT_MARGIN)


def test_the_first_hit_of_many_points_is_the_first_of_one_by_one():
    rng = np.random.default_rng(3)
    world = _random_world(rng, 2)
    model = CollisionModel(world, 0.1)
    points = rng.uniform(world.lo, world.hi, size=(60, 2))
    one_by_one = [i for i, p in enumerate(points) if model.first_hit(p[None]) == 0]
    assert one_by_one and model.first_hit(points) == one_by_one[0]
    assert model.first_hit(points[[i for i in range(60) if i not in one_by_one]]) == -1


def test_a_mesh_world_has_no_grid_test():
    import trimesh

    from fbnt_ompl.core.maps.mesh import _voxelise

    world = _voxelise(trimesh.creation.box((1, 1, 1)), 0.1)
    assert CollisionModel(world, 0.1).first_hit(np.zeros((1, 3))) is None


def test_a_point_that_is_not_a_number_collides():
    rng = np.random.default_rng(4)
    world = _random_world(rng, 2)
    model = CollisionModel(world, 0.1)
    free = next(p for p in rng.uniform(world.lo, world.hi, size=(200, 2)) if model.first_hit(p[None]) == -1)
    assert model.first_hit(np.array([free, [np.nan, free[1]], free])) == 1
