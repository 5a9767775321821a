"""The generated two-storey building: a closed mesh of separate boxes whose two storeys one robot can reach."""

from __future__ import annotations

import numpy as np
import pytest

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.maps.building3d import BuildingConfig, generate_building, write_building
from fbnt_ompl.core.maps.mesh import load_mesh_world
from fbnt_ompl.core.maps.registry import MAPS_DIR, load_map, shipped


@pytest.fixture(scope="module")
def building(tmp_path_factory):
    path = write_building(tmp_path_factory.mktemp("b3d") / "b.obj")
    return path, load_mesh_world(path, resolution=0.1)


def test_every_box_stays_a_watertight_body(building):
    path, world = building
    mesh = generate_building()
    assert len(mesh.faces) % 12 == 0  # boxes only
    assert world.meta["watertight_bodies"] == len(mesh.faces) // 12 and world.meta["open_bodies"] == 0


def test_both_storeys_are_one_robots_reach_through_the_shaft(building):
    _, world = building
    cfg = BuildingConfig()
    grid = world.planning_grid(0.2)
    labels = grid.components(0.2)
    ground = np.array([[1.0, 1.0, 1.0]])  # the ground floor's west room
    upper = np.array([[3.0, 1.2, cfg.storey + cfg.slab + 1.5]])  # the upper floor's corridor
    cells = [tuple(np.floor((p[0] - grid.origin) / grid.resolution).astype(int)) for p in (ground, upper)]
    assert labels[cells[0]] > 0 and labels[cells[0]] == labels[cells[1]]
    assert np.unique(labels[labels > 0]).size == 1  # one component: the margin outside the walls is too thin
    # closing the shaft splits the storeys
    import trimesh

    closed = trimesh.util.concatenate([generate_building(), trimesh.creation.box(
        (cfg.shaft, cfg.shaft, cfg.slab),
        trimesh.transformations.translation_matrix((cfg.length - cfg.wall - cfg.shaft / 2,
                                                    cfg.width - cfg.wall - cfg.shaft / 2,
                                                    cfg.storey + cfg.slab / 2)))])
    from fbnt_ompl.core.maps.mesh import _voxelise

    split = _voxelise(closed, 0.1).planning_grid(0.2).components(0.2)
    assert np.unique(split[split > 0]).size == 2


def test_the_building_has_over_300_cubic_metres_inside(building):
    _, world = building
    cfg = BuildingConfig()
    idx = np.argwhere(~world.occupied)
    centres = world.origin + (idx + 0.5) * world.resolution
    hi = np.array([cfg.length, cfg.width, 2 * cfg.storey + cfg.slab])
    within = np.all((centres > 0) & (centres < hi), axis=1)
    assert within.sum() * world.resolution ** 3 > 300


def test_the_same_seed_gives_the_same_mesh_and_another_moves_the_furniture():
    a, b = generate_building(), generate_building()
    assert np.array_equal(a.vertices, b.vertices)
    c = generate_building(BuildingConfig(seed=8))
    assert c.vertices.shape == a.vertices.shape and not np.allclose(c.vertices, a.vertices)


@pytest.mark.parametrize("bad, match", [(dict(length=4.0), "at least 6 m"), (dict(door_height=3.0), "door height"),
                                        (dict(shaft=5.0), "shaft"), (dict(wall=0.0), "wall")])
def test_a_building_that_does_not_fit_is_refused(bad, match):
    with pytest.raises(InputError, match=match):
        generate_building(BuildingConfig(**bad))


def test_the_shipped_file_is_the_generators():
    entry = shipped("two_storey")
    assert entry is not None and "generated" in entry.source
    shipped_mesh = load_map("two_storey").mesh
    assert np.allclose(np.sort(shipped_mesh.vertices, axis=0), np.sort(generate_building().vertices, axis=0),
                       atol=1e-6)
    assert (MAPS_DIR / entry.path).suffix == ".obj"
