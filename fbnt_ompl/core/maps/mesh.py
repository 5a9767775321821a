"""Triangle meshes (OBJ, STL, PLY, ...) as worlds: a 3D voxel grid with the mesh for FCL, or a 2D slice.

3D: voxels over the mesh bounds (padded by ``PAD_VOXELS`` on every side). Each connected body of
the mesh that is watertight is filled (column ray parity along z); bodies with holes only mark the
voxels their surface passes through. ``world.mesh`` keeps the trimesh, so the collision model
collides with the real triangles (note: FCL meshes are surfaces, so a robot sphere wholly inside a
solid is not reported in collision; the grid is the volumetric truth).

2D: the cross-section at ``slice_height`` metres (plane z = slice_height) rasterised into a grid;
the inside of watertight bodies is occupied (scanline parity of the section loops), and cells
touched by any section segment are occupied too. ``world.mesh`` is None.

Units: the mesh's coordinates are taken as metres, z up.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.world import MAX_COORDINATE, GridWorld, check_resolution

log = logging.getLogger(__name__)

PAD_VOXELS = 2
"""Free cells added around the mesh bounds on every side."""
TARGET_VOXELS_3D = 96
"""Default 3D resolution: the longest axis of the bounds spans about this many voxels."""
TARGET_PIXELS_2D = 256
"""Default 2D resolution: the longest side of the slice spans about this many cells (but >= 0.02 m)."""

# a small irrational offset keeps sample rays off mesh edges and vertices on round coordinates
_JITTER = np.array([0.1234567, 0.2718281])


def _read_mesh(path: Path):
    import trimesh

    if not path.exists():
        raise InputError(f"{path}: mesh file not found")
    if not path.is_file():
        raise InputError(f"{path}: not a file (expected an .obj, .stl or .ply mesh)")
    try:
        loaded = trimesh.load(str(path), force="mesh", process=True)
    except ImportError as exc:
        if exc.name != "charset_normalizer":
            raise InputError(f"{path}: not a readable mesh (trimesh needs the missing package '{exc.name}')") from None
        # trimesh decodes text that is not UTF-8 with charset_normalizer, an optional package it may lack:
        # the file is neither a mesh trimesh can parse as binary nor UTF-8 text
        raise InputError(f"{path}: not a readable mesh (neither a valid binary mesh nor UTF-8 text)") from None
    except Exception as exc:  # trimesh raises many kinds of errors for bad files
        raise InputError(f"{path}: not a readable mesh ({type(exc).__name__}: {exc})".splitlines()[0]) from None
    if isinstance(loaded, list):
        loaded = trimesh.util.concatenate(loaded) if loaded else None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise InputError(f"{path}: not a readable mesh (no triangles); expected an .obj, .stl or .ply with faces")
    if not np.all(np.isfinite(loaded.vertices)):
        raise InputError(f"{path}: mesh has non-finite vertex coordinates")
    reach = float(np.abs(loaded.bounds).max())
    if reach > MAX_COORDINATE:
        raise InputError(f"{path}: mesh coordinates reach {reach:g} m; expected them within {MAX_COORDINATE:g} m "
                         "of 0")
    ext = loaded.bounds[1] - loaded.bounds[0]
    if not np.all(ext[:2] > 0):
        raise InputError(f"{path}: mesh is flat in x or y (extent {ext.round(4).tolist()} m); nothing to map")
    return loaded


def _bodies(mesh):
    """(watertight bodies, open bodies) of a mesh, split into connected components."""
    try:
        parts = mesh.split(only_watertight=False, repair=False)
    except Exception:  # pragma: no cover - graph backend problems: treat as one body
        parts = [mesh]
    if len(parts) == 0:
        parts = [mesh]
    solid = [p for p in parts if p.is_watertight]
    shell = [p for p in parts if not p.is_watertight]
    return solid, shell


def _grid_frame(lo: np.ndarray, hi: np.ndarray, res: float):
    """Origin and shape of a grid covering [lo, hi] with PAD_VOXELS free cells around."""
    n = np.ceil((hi - lo) / res - 1e-9).astype(int) + 1
    origin = lo - (PAD_VOXELS + 0.5 * (n * res - (hi - lo)) / res) * res
    shape = n + 2 * PAD_VOXELS
    return origin, shape


def _column_hits(body, origin: np.ndarray, shape: np.ndarray, res: float):
    """Where vertical lines through the column centres cross the body's triangles.

    Returns ``(ix, iy, z)``: column indices and crossing heights in metres, one entry per crossing.
    Each triangle is tested against the column centres in its x/y bounding box (barycentric test in
    the x/y projection); faces that are vertical (no x/y area) never count.
    """
    tri = np.asarray(body.triangles, float)  # [F, 3, 3]
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    keep = np.abs(det) > 1e-14
    tri, det = tri[keep], det[keep]
    if len(tri) == 0:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
    off = origin[:2] + (0.5 + _JITTER * 1e-4) * res  # centre of column (0, 0), jittered
    lo = np.ceil((tri[:, :, :2].min(axis=1) - off) / res).astype(np.int64)
    hi = np.floor((tri[:, :, :2].max(axis=1) - off) / res).astype(np.int64)
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, np.asarray(shape[:2]) - 1)
    n = np.maximum(hi - lo + 1, 0)  # [F, 2]
    count = n[:, 0] * n[:, 1]
    f = np.repeat(np.arange(len(tri)), count)
    if f.size == 0:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
    k = np.arange(f.size) - np.repeat(np.cumsum(count) - count, count)  # index within each triangle's box
    ix = lo[f, 0] + k // n[f, 1]
    iy = lo[f, 1] + k % n[f, 1]
    px, py = off[0] + ix * res, off[1] + iy * res
    t = tri[f]
    a, b, c = t[:, 0], t[:, 1], t[:, 2]
    u = ((px - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (py - a[:, 1])) / det[f]
    v = ((b[:, 0] - a[:, 0]) * (py - a[:, 1]) - (px - a[:, 0]) * (b[:, 1] - a[:, 1])) / det[f]
    inside = (u >= 0) & (v >= 0) & (u + v <= 1)
    z = a[:, 2] + u * (b[:, 2] - a[:, 2]) + v * (c[:, 2] - a[:, 2])
    return ix[inside], iy[inside], z[inside]


def _fill_columns(body, origin: np.ndarray, shape: np.ndarray, res: float, occ: np.ndarray) -> None:
    """Mark voxels whose centre is inside a watertight body: parity of surface crossings below it."""
    ix, iy, z = _column_hits(body, origin, shape, res)
    if z.size == 0:
        return
    zc = origin[2] + (np.arange(shape[2]) + 0.5) * res  # voxel centres along z
    iz = np.searchsorted(zc, z)  # first voxel centre above each crossing
    # work in the body's bounding block only (many small bodies stay cheap)
    x0, y0, z0 = ix.min(), iy.min(), iz.min()
    x1, y1, z1 = ix.max() + 1, iy.max() + 1, min(iz.max() + 1, shape[2])
    toggles = np.zeros((x1 - x0, y1 - y0, z1 - z0 + 1), dtype=np.int32)
    np.add.at(toggles, (ix - x0, iy - y0, iz - z0), 1)
    occ[x0:x1, y0:y1, z0:z1] |= (np.cumsum(toggles, axis=2)[:, :, :-1] % 2) == 1


def _mark_surface(mesh, origin: np.ndarray, shape: np.ndarray, res: float, occ: np.ndarray) -> None:
    """Mark the voxels the mesh surface passes through (sampled at half a voxel)."""
    pts = _sample_surface(np.asarray(mesh.triangles, float), 0.5 * res)
    idx = np.floor((pts - origin) / res).astype(np.int64)
    ok = np.all((idx >= 0) & (idx < shape), axis=1)
    occ[tuple(idx[ok].T)] = True


def _sample_surface(tri: np.ndarray, step: float) -> np.ndarray:
    """Points ``[P, 3]`` covering triangles ``[F, 3, 3]`` at spacing ``step`` (metres) or less.

    Each triangle is sampled on a grid spanned by its longest and shortest edge from their common
    vertex (so slivers cost about their area, not their longest edge squared), plus its third edge.
    """
    if len(tri) == 0:
        return np.zeros((0, 3))
    e = np.linalg.norm(tri[:, [1, 2, 0]] - tri[:, [2, 0, 1]], axis=2)  # e[:, k]: edge opposite vertex k
    apex = np.argsort(e, axis=1)[:, 1]  # opposite the middle edge: between the longest and shortest
    a = tri[np.arange(len(tri)), apex]
    b = tri[np.arange(len(tri)), (apex + 1) % 3]
    c = tri[np.arange(len(tri)), (apex + 2) % 3]
    ku = np.maximum(1, np.ceil(np.linalg.norm(b - a, axis=1) / step)).astype(np.int64)
    kv = np.maximum(1, np.ceil(np.linalg.norm(c - a, axis=1) / step)).astype(np.int64)
    count = (ku + 1) * (kv + 1)
    f = np.repeat(np.arange(len(tri)), count)
    k = np.arange(f.size) - np.repeat(np.cumsum(count) - count, count)
    u = (k // (kv[f] + 1)) / ku[f]
    v = (k % (kv[f] + 1)) / kv[f]
    keep = u + v <= 1 + 1e-12
    f, u, v = f[keep], u[keep, None], v[keep, None]
    grid = a[f] + u * (b[f] - a[f]) + v * (c[f] - a[f])
    kb = np.maximum(1, np.ceil(np.linalg.norm(c - b, axis=1) / step)).astype(np.int64) + 1
    g = np.repeat(np.arange(len(tri)), kb)
    t = ((np.arange(g.size) - np.repeat(np.cumsum(kb) - kb, kb)) / (kb[g] - 1))[:, None]
    edge = b[g] + t * (c[g] - b[g])
    return np.concatenate([grid, edge])


def _voxelise(mesh, res: float, source: str = "") -> GridWorld:
    lo, hi = mesh.bounds
    origin, shape = _grid_frame(lo, hi, res)
    occ = np.zeros(tuple(shape), dtype=bool)
    solid, shell = _bodies(mesh)
    for body in solid:
        _fill_columns(body, origin, shape, res, occ)
    _mark_surface(mesh, origin, shape, res, occ)
    return GridWorld(occupied=occ, resolution=res, origin=origin, mesh=mesh, source=source,
                     meta={"format": "mesh", "watertight_bodies": len(solid), "open_bodies": len(shell)})


def _section_segments(body, z: float) -> np.ndarray:
    """Section of a body with the plane z: line segments ``[S, 2, 2]`` (x, y)."""
    from trimesh.intersections import mesh_plane

    try:
        seg = mesh_plane(body, plane_normal=[0.0, 0.0, 1.0], plane_origin=[0.0, 0.0, z])
    except ValueError:
        return np.zeros((0, 2, 2))
    return np.asarray(seg, float).reshape(-1, 2, 3)[:, :, :2]


def _fill_scanlines(seg: np.ndarray, origin: np.ndarray, shape: np.ndarray, res: float, occ: np.ndarray) -> None:
    """Even-odd fill of closed section loops: each cell row counts the segment crossings left of a cell."""
    if len(seg) == 0:
        return
    y_first = origin[1] + (0.5 + _JITTER[1] * 1e-4) * res  # centre of row 0, jittered off vertices
    (x0, y0), (x1, y1) = seg[:, 0].T, seg[:, 1].T
    ylo, yhi = np.minimum(y0, y1), np.maximum(y0, y1)
    r0 = np.maximum(np.ceil((ylo - y_first) / res).astype(np.int64), 0)  # rows with ylo <= yc < yhi
    r1 = np.minimum(np.ceil((yhi - y_first) / res).astype(np.int64), shape[1])
    count = np.maximum(r1 - r0, 0)
    sid = np.repeat(np.arange(len(seg)), count)
    if sid.size == 0:
        return
    rows = r0[sid] + np.arange(sid.size) - np.repeat(np.cumsum(count) - count, count)
    yc = y_first + rows * res
    xs = x0[sid] + (yc - y0[sid]) * (x1[sid] - x0[sid]) / (y1[sid] - y0[sid])
    xc = origin[0] + (np.arange(shape[0]) + 0.5) * res
    toggles = np.zeros((shape[0] + 1, shape[1]), dtype=np.int32)
    np.add.at(toggles, (np.searchsorted(xc, xs), rows), 1)  # first cell centre right of the crossing
    occ |= (np.cumsum(toggles, axis=0)[:-1] % 2) == 1


def _mark_segments(seg: np.ndarray, origin: np.ndarray, shape: np.ndarray, res: float, occ: np.ndarray) -> None:
    """Mark the cells any segment passes through (each sampled at below half a cell)."""
    if len(seg) == 0:
        return
    length = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
    k = np.ceil(length / (0.5 * res)).astype(np.int64) + 1  # samples per segment, both ends included
    sid = np.repeat(np.arange(len(seg)), k)
    j = np.arange(sid.size) - np.repeat(np.cumsum(k) - k, k)
    t = (j / np.maximum(k[sid] - 1, 1))[:, None]
    pts = seg[sid, 0] * (1 - t) + seg[sid, 1] * t
    idx = np.floor((pts - origin) / res).astype(np.int64)
    ok = np.all((idx >= 0) & (idx < shape), axis=1)
    occ[tuple(idx[ok].T)] = True


def _slice(mesh, z: float, res: float, source: str = "") -> GridWorld:
    lo, hi = mesh.bounds
    origin, shape = _grid_frame(lo[:2], hi[:2], res)
    occ = np.zeros(tuple(shape), dtype=bool)
    solid, shell = _bodies(mesh)
    n_seg = 0
    for body in solid + shell:
        if not (body.bounds[0, 2] <= z <= body.bounds[1, 2]):
            continue
        seg = _section_segments(body, z)
        n_seg += len(seg)
        if body.is_watertight:
            _fill_scanlines(seg, origin, shape, res, occ)
        _mark_segments(seg, origin, shape, res, occ)
    log.debug("mesh slice at z=%.3f m: %d segments, %d occupied cells", z, n_seg, int(occ.sum()))
    return GridWorld(occupied=occ, resolution=res, origin=origin, mesh=None, source=source,
                     meta={"format": "mesh-slice", "slice_height": z, "watertight_bodies": len(solid),
                           "open_bodies": len(shell)})


def load_mesh_world(path: str | os.PathLike, resolution: float | None = None,
                    slice_height: float | None = None) -> GridWorld:
    """Load a mesh file as a 3D voxel world (``world.mesh`` set) or, with ``slice_height``, a 2D slice.

    ``resolution``: voxel/cell size in metres; default about 1/96 of the longest 3D extent (3D) or
    1/256 of the longest x/y extent but at least 0.02 m (2D). ``slice_height``: z in metres, within
    the mesh's z range. Raises InputError for a missing/unreadable/empty mesh or a bad value.
    """
    path = Path(path)
    if resolution is not None:
        resolution = check_resolution(resolution, "mesh resolution")
    mesh = _read_mesh(path)
    lo, hi = mesh.bounds
    if slice_height is None:
        res = float(resolution) if resolution is not None else float((hi - lo).max() / TARGET_VOXELS_3D)
        n = np.ceil((hi - lo) / res) + 2 * PAD_VOXELS
        if np.prod(n) > 64e6:
            raise InputError(f"{path}: resolution {res:g} m gives {int(np.prod(n)):,} voxels (limit 64M); use a coarser one")
        world = _voxelise(mesh, res, str(path))
    else:
        z = float(slice_height)
        if not (np.isfinite(z) and lo[2] <= z <= hi[2]):
            raise InputError(f"{path}: slice height {slice_height} m is outside the mesh's z range "
                             f"[{lo[2]:.3f}, {hi[2]:.3f}] m")
        res = float(resolution) if resolution is not None else max(0.02, float((hi[:2] - lo[:2]).max() / TARGET_PIXELS_2D))
        n = np.ceil((hi[:2] - lo[:2]) / res) + 2 * PAD_VOXELS
        if np.prod(n) > 64e6:
            raise InputError(f"{path}: resolution {res:g} m gives {int(np.prod(n)):,} cells (limit 64M); use a coarser one")
        world = _slice(mesh, z, res, str(path))
    world.name = path.stem
    world.source = str(path)
    log.info("mesh %s: %s grid at %.4g m, %d occupied cells", path.name, world.occupied.shape, res,
             int(world.occupied.sum()))
    return world
