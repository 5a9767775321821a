"""Mesh worlds: 3D voxels + FCL mesh, 2D slices, and bad inputs."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest
import trimesh

from fbnt_ompl.core.collision import CollisionModel
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.maps.mesh import load_mesh_world
from fbnt_ompl.core.maps.registry import load_map


def _box(extent, centre):
    return trimesh.creation.box(extent, trimesh.transformations.translation_matrix(centre))


def _room() -> trimesh.Trimesh:
    """A 4 x 3 m room, 2.5 m high: floor slab 0.1 m under z = 0, walls 0.1 m thick, a 0.4 m pillar at (1, 1).

    The boxes share no vertices (walls start 1 mm above the slab, side walls fit between the end
    walls), so each stays a separate watertight body after vertex merging.
    """
    h, z = 2.5, 0.001
    parts = [
        _box((4, 3, 0.1), (2, 1.5, -0.05)),
        _box((4, 0.1, h), (2, 0.05, z + h / 2)),
        _box((4, 0.1, h), (2, 2.95, z + h / 2)),
        _box((0.1, 2.8, h), (0.05, 1.5, z + h / 2)),
        _box((0.1, 2.8, h), (3.95, 1.5, z + h / 2)),
        _box((0.4, 0.4, h - 0.1), (1, 1, z + 0.05 + h / 2)),
    ]
    return trimesh.util.concatenate(parts)


@pytest.fixture(scope="module")
def room_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("mesh")
    m = _room()
    obj, stl = d / "room.obj", d / "room.stl"
    m.export(obj)
    m.export(stl)
    return obj, stl


PILLAR = [1.0, 1.0, 1.0]
FREE = [[2.5, 2.0, 1.0], [3.0, 1.0, 2.0], [1.5, 1.0, 1.0], [2.0, 1.5, 0.5]]
SOLID = [PILLAR, [0.05, 1.5, 1.0], [2.0, 1.5, -0.05], [1.15, 1.0, 1.2], [3.95, 2.0, 2.0]]


@pytest.mark.parametrize("which", [0, 1])
def test_voxels_3d(room_files, which):
    w = load_mesh_world(room_files[which])
    assert w.dim == 3 and w.mesh is not None
    assert 64 <= max(w.occupied.shape) <= 128
    assert np.all(w.lo < [0, 0, -0.1]) and np.all(w.hi > [4, 3, 2.5])
    assert w.meta["watertight_bodies"] == 6 and w.meta["open_bodies"] == 0
    assert w.is_occupied_cell(np.array(SOLID)).all()
    assert not w.is_occupied_cell(np.array(FREE)).any()
    # the pillar is filled through (watertight), not just its surface
    c = w.to_cell(np.array([PILLAR]))[0]
    assert w.occupied[c[0], c[1], :].sum() >= 2.5 / w.resolution


def test_collision_agrees_3d(room_files):
    w = load_mesh_world(room_files[0], resolution=0.05)
    cm = CollisionModel(w, 0.1)
    assert cm.n_primitives >= 1
    for p in FREE:
        assert not cm.in_collision(np.array(p)), p
        assert not w.is_occupied_cell(np.array([p]))[0]
    # points within the robot radius of a surface: occupied cell and FCL contact
    for p in ([0.05, 1.5, 1.0], [1.15, 1.0, 1.2], [2.0, 1.5, 0.05], [1.25, 1.0, 1.0], [2.0, 1.5, -0.05]):
        assert cm.in_collision(np.array(p)), p
        near = w.is_occupied_cell(np.array([p]))[0] or w.distance(np.array([p]))[0] < 0.1
        assert near, p


def test_slice_2d(room_files):
    w = load_mesh_world(room_files[1], slice_height=1.0, resolution=0.02)
    assert w.dim == 2 and w.mesh is None and w.meta["slice_height"] == 1.0
    assert w.is_occupied_cell(np.array([[1.0, 1.0], [0.05, 1.5], [3.95, 1.5], [2.0, 2.95]])).all()
    assert not w.is_occupied_cell(np.array([[2.5, 2.0], [1.5, 1.0], [0.5, 0.5]])).any()
    inside = (3.8 * 2.8 - 0.16)  # room floor minus pillar
    pad = float(np.prod(w.extent)) - 12.0
    assert w.free_area == pytest.approx(inside + pad, rel=0.06)
    # via the registry, default resolution
    w2 = load_map(room_files[0], slice_height=1.0)
    assert w2.dim == 2 and w2.is_occupied_cell(np.array([[1.0, 1.0]]))[0]


def test_open_mesh_marks_surface(tmp_path):
    m = trimesh.creation.box((1, 1, 1))
    m.update_faces(np.arange(len(m.faces)) >= 2)  # drop one face: not watertight
    p = tmp_path / "open.ply"
    m.export(p)
    w = load_mesh_world(p, resolution=0.05)
    assert w.meta["open_bodies"] >= 1
    assert not w.is_occupied_cell(np.array([[0.0, 0.0, 0.0]]))[0]  # centre stays free
    assert w.is_occupied_cell(np.array([[0.0, 0.0, 0.5 - 1e-3]]))[0] or w.is_occupied_cell(
        np.array([[0.0, 0.0, -0.5 + 1e-3]]))[0]


def test_bad_inputs(tmp_path, room_files):
    with pytest.raises(InputError, match="not found"):
        load_mesh_world(tmp_path / "nope.obj")
    junk = tmp_path / "junk.stl"
    junk.write_bytes(b"\x00\x01garbage" * 3)
    with pytest.raises(InputError, match="junk.stl"):
        load_mesh_world(junk)
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing here\n")
    with pytest.raises(InputError, match="empty.obj"):
        load_mesh_world(empty)
    with pytest.raises(InputError, match="outside the mesh's z range"):
        load_mesh_world(room_files[0], slice_height=3.0)
    with pytest.raises(InputError, match="resolution"):
        load_mesh_world(room_files[0], resolution=-1.0)
    with pytest.raises(InputError, match="nope.stl"):
        load_map(tmp_path / "nope.stl")


@pytest.mark.parametrize("content", [
    b"solid x\n\xff\xfe\x80 not utf-8 \x81\nendsolid\n",  # trimesh's text path wants charset_normalizer here
    b"\x00" * 84 + b"\xff\xff\xff\x7f",  # a binary STL header promising far more triangles than follow
])
@pytest.mark.parametrize("with_charset_normalizer", [False, True])
def test_unreadable_mesh(tmp_path, monkeypatch, content, with_charset_normalizer):
    """The same one-line refusal whether or not trimesh finds charset_normalizer (a stand-in is put in place)."""
    if with_charset_normalizer:
        stub = types.ModuleType("charset_normalizer")
        stub.detect = lambda data: {"encoding": "latin-1", "confidence": 1.0}
        monkeypatch.setitem(sys.modules, "charset_normalizer", stub)
    else:
        monkeypatch.setitem(sys.modules, "charset_normalizer", None)  # import fails, as in this venv
    junk = tmp_path / "garbage.stl"
    junk.write_bytes(content)
    with pytest.raises(InputError, match="garbage.stl: not a readable mesh") as exc:
        load_map(junk)
    assert "charset_normalizer" not in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # trimesh's vertex merging overflows on 1e300
@pytest.mark.parametrize("scale", [1e300, 1e7])
def test_mesh_coordinates_out_of_range(tmp_path, scale):
    """A tetrahedron written as OBJ text (an STL's float32 would turn 1e300 into inf)."""
    verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float) * scale
    path = tmp_path / "huge.obj"
    path.write_text("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in verts) + "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    with pytest.raises(InputError, match="coordinates reach") as exc:
        load_mesh_world(path)
    assert "huge.obj" in str(exc.value)


@pytest.mark.parametrize("res", [0.0, -1.0, float("nan"), float("inf"), 1e300, 1e-9])
def test_bad_mesh_resolution(room_files, res):
    with pytest.raises(InputError, match="mesh resolution"):
        load_mesh_world(room_files[0], resolution=res)
    with pytest.raises(InputError, match="mesh resolution"):
        load_mesh_world(room_files[0], resolution=res, slice_height=1.0)
