"""The FCL collision model of a world and its robot, and the exact grid test the planners' checks use beside it.

2D: the occupied cells are merged into few axis-aligned rectangles (greedy row runs merged
across rows), each an FCL box of unit height centred on z = 0; the robot is a sphere of radius
``robot_radius`` at z = 0, so sphere-vs-box equals disc-vs-rectangle. Thin walls just outside the
map border keep the robot inside. 3D mesh worlds collide the sphere with the mesh as a BVH; 3D grids without a mesh
collide it with a box per occupied voxel.

Where FCL's obstacles are the grid's cells (every world without a mesh), :meth:`CollisionModel.first_hit` answers the
same question for many points in one compiled call, from the cells themselves: the robot collides where its centre is
within ``robot_radius`` (plus :data:`EXACT_MARGIN`) of an occupied cell's square or cube, or of the map border. The
planners' state and motion checks use it (``fbnt_ompl.ompl.setup.first_collision``); the
:class:`~fbnt_ompl.core.validate.Validator` keeps asking FCL point by point, so it judges the paths by a second
implementation. The margin makes the grid test the stricter of the two: a point it passes, FCL passes too.
"""

from __future__ import annotations

import logging
import math

import fcl
import numpy as np
from numba import njit

from fbnt_ompl.core.sdf import _clearance, _clearance_2d, world_grid
from fbnt_ompl.core.world import GridWorld

log = logging.getLogger(__name__)

EXACT_MARGIN = 1e-7
"""Metres added to the robot radius by the grid test (:meth:`CollisionModel.first_hit`), so that floating-point
rounding never lets it pass a point that FCL finds in contact."""

SURE_FREE_GRID_CELLS = 2.5
"""Cells by which the interpolated signed distance of a point must exceed the robot radius for the grid test to skip
it (:meth:`CollisionModel.first_hit_along`). The grid holds, at free cell centres, the distance to the nearest
occupied cell's centre less half a cell; that distance is 1-Lipschitz, every centre the interpolation uses lies within
``sqrt(d)`` cells of the point and a cell's box reaches ``sqrt(d) / 2`` cells from its centre, so the point's
distance to every occupied box is at least the interpolated value less ``1.5 sqrt(d) - 0.5`` cells (1.62 in 2D, 2.10
in 3D)."""


def merge_rectangles(occupied: np.ndarray) -> np.ndarray:
    """Cover the True cells of a 2D grid ``[nx, ny]`` with disjoint rectangles.

    Returns ``[M, 4]`` integer ``(ix0, iy0, ix1, iy1)`` with exclusive upper ends: runs along x in
    each row ``iy``, then a run continues the rectangle above it when it has the same x-span.
    """
    occ = np.asarray(occupied, bool)
    open_rects: dict[tuple[int, int], int] = {}  # (ix0, ix1) -> iy0 of a rectangle still growing
    done = []
    nx, ny = occ.shape
    for iy in range(ny + 1):
        runs = set()
        if iy < ny:
            col = np.concatenate([[False], occ[:, iy], [False]]).astype(np.int8)
            edges = np.flatnonzero(np.diff(col))
            runs = set(zip(edges[0::2].tolist(), edges[1::2].tolist()))
        for span in list(open_rects):
            if span not in runs:
                done.append((span[0], open_rects.pop(span), span[1], iy))
        for span in runs:
            open_rects.setdefault(span, iy)
    return np.array(done, dtype=np.int64).reshape(-1, 4)


class CollisionModel:
    """FCL obstacles of a world and a sphere robot; queries take metric points ``[d]``."""

    def __init__(self, world: GridWorld, robot_radius: float):
        if not robot_radius > 0:
            raise ValueError(f"robot radius {robot_radius}: expected a positive number of metres")
        self.world = world
        self.robot_radius = float(robot_radius)
        self._objects = self._build_obstacles()
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        self.manager.registerObjects(self._objects)
        self.manager.setup()
        self.robot = fcl.CollisionObject(fcl.Sphere(self.robot_radius), fcl.Transform())
        self._request = fcl.CollisionRequest()
        self._pos = np.zeros(3)
        pad = 3 - world.dim
        self._grid_args = None if world.mesh is not None else (
            np.ascontiguousarray(world.occupied.reshape(world.occupied.shape + (1,) * pad)),  # [nx, ny, nz]
            np.append(np.asarray(world.origin, float), [0.0] * pad), float(world.resolution),
            self.robot_radius + EXACT_MARGIN, np.asarray(world.lo, float), np.asarray(world.hi, float))
        """The compiled grid test's arguments (:meth:`first_hit`), None for a mesh world."""
        log.debug("collision model: %d FCL primitives for %s", len(self._objects), world.name)

    @property
    def n_primitives(self) -> int:
        """Number of FCL obstacle objects (boxes, walls or one mesh)."""
        return len(self._objects)

    def _build_obstacles(self) -> list:
        w = self.world
        objs = []
        if w.mesh is not None:
            m = w.mesh
            bvh = fcl.BVHModel()
            bvh.beginModel(len(m.vertices), len(m.faces))
            bvh.addSubModel(np.asarray(m.vertices, float), np.asarray(m.faces, np.int32))
            bvh.endModel()
            objs.append(fcl.CollisionObject(bvh, fcl.Transform()))
        elif w.dim == 2:
            res = w.resolution
            for ix0, iy0, ix1, iy1 in merge_rectangles(w.occupied):
                size = np.array([ix1 - ix0, iy1 - iy0]) * res
                centre = w.origin + np.array([ix0 + ix1, iy0 + iy1]) * 0.5 * res
                objs.append(fcl.CollisionObject(fcl.Box(size[0], size[1], 1.0),
                                                fcl.Transform(np.array([centre[0], centre[1], 0.0]))))
        else:
            res = w.resolution
            idx = np.argwhere(w.occupied)
            for c in idx:
                centre = w.origin + (c + 0.5) * res
                objs.append(fcl.CollisionObject(fcl.Box(res, res, res), fcl.Transform(centre)))
        objs.extend(self._border_walls())
        return objs

    def _border_walls(self) -> list:
        """Slabs just outside each face of the map bounds (thickness 1 m)."""
        w = self.world
        lo, hi, d = w.lo, w.hi, w.dim
        walls = []
        thick = 1.0
        for axis in range(d):
            for side in (0, 1):
                size = np.append(hi - lo + 2 * thick, [1.0] * (3 - d))
                size[axis] = thick
                centre = np.append((lo + hi) / 2, [0.0] * (3 - d))
                centre[axis] = lo[axis] - thick / 2 if side == 0 else hi[axis] + thick / 2
                walls.append(fcl.CollisionObject(fcl.Box(*size), fcl.Transform(centre)))
        return walls

    def _place(self, q) -> None:
        self._pos[: len(q)] = q[: len(self._pos)]
        self.robot.setTranslation(self._pos)

    def first_hit(self, points: np.ndarray) -> int | None:
        """Index of the first of ``points [n, d]`` where the robot touches an occupied cell or the map border (or
        lies outside the map), or -1 where none does: exact on the cells, as FCL's boxes are, in one compiled call.
        None for a mesh world (FCL collides with its triangles; ask :meth:`in_collision`)."""
        if self._grid_args is None:
            return None
        pts = np.asarray(points, dtype=float).reshape(-1, self.world.dim)
        return int(_first_hit(pts if pts.flags.c_contiguous else np.ascontiguousarray(pts), *self._grid_args))

    def first_hit_along(self, path: np.ndarray, step: float) -> int | None:
        """:meth:`first_hit` of ``densify(path, step)[1:]`` (the interior and end points of every motion of the polyline
        ``path [n, d]``, as :func:`~fbnt_ompl.core.paths.densify` places them), without making them first and with
        the cell test skipped where the map's signed distance proves the point free (:data:`SURE_FREE_GRID_CELLS`):
        the same answer. None for a mesh world."""
        if self._grid_args is None:
            return None
        sd, shape, gstrides, sd_origin, _ = world_grid(self.world)  # made once per world
        sure = self._grid_args[3] + SURE_FREE_GRID_CELLS * self.world.resolution
        p = np.ascontiguousarray(path, dtype=float).reshape(-1, self.world.dim)
        return int(_first_hit_along(p, float(step), sure, sd, shape, gstrides, sd_origin, *self._grid_args))

    def in_collision(self, q) -> bool:
        """Whether the robot centred at metric point ``q`` touches an obstacle or the map border."""
        self._place(q)
        data = fcl.CollisionData(request=self._request)
        self.manager.collide(self.robot, data, fcl.defaultCollisionCallback)
        if data.result.is_collision:
            return True
        # FCL sees only a mesh's surface: a sphere wholly inside a filled solid is caught by the voxels
        return self.world.mesh is not None and bool(self.world.is_occupied_cell(np.asarray(q)[None])[0])

    def clearance(self, q) -> float:
        """Distance in metres from the robot's surface to the nearest obstacle (<= 0 in collision)."""
        self._place(q)
        data = fcl.DistanceData()
        self.manager.distance(self.robot, data, fcl.defaultDistanceCallback)
        return float(data.result.min_distance)


@njit(cache=True, inline="always")
def _near_border(p, r, lo, hi):
    """Whether ``p [d]`` is nearer than ``r`` to the map border (``lo, hi [d]``), past it, or not a number."""
    for a in range(p.shape[0]):
        if not (p[a] - lo[a] >= r and hi[a] - p[a] >= r):
            return True
    return False


@njit(cache=True)
def _hits(p, occ, origin, res, r, lo, hi):
    """Whether the robot of radius ``r`` at ``p [d]`` is nearer than ``r`` to an occupied cell's box of ``occ
    [nx, ny, nz]`` (nz 1 in 2D) or to the map border (``lo, hi [d]``), or ``p`` is not a number."""
    nx, ny, nz = occ.shape
    dim = p.shape[0]
    r2 = r * r
    if _near_border(p, r, lo, hi):
        return True
    i0 = max(int(np.floor((p[0] - r - origin[0]) / res)), 0)
    i1 = min(int(np.floor((p[0] + r - origin[0]) / res)), nx - 1)
    j0 = max(int(np.floor((p[1] - r - origin[1]) / res)), 0)
    j1 = min(int(np.floor((p[1] + r - origin[1]) / res)), ny - 1)
    l0, l1 = 0, 0
    if dim == 3:
        l0 = max(int(np.floor((p[2] - r - origin[2]) / res)), 0)
        l1 = min(int(np.floor((p[2] + r - origin[2]) / res)), nz - 1)
    for i in range(i0, i1 + 1):
        x0 = origin[0] + i * res
        dx = max(x0 - p[0], 0.0, p[0] - (x0 + res))
        for j in range(j0, j1 + 1):
            y0 = origin[1] + j * res
            dy = max(y0 - p[1], 0.0, p[1] - (y0 + res))
            if dx * dx + dy * dy >= r2:
                continue
            for l in range(l0, l1 + 1):
                if not occ[i, j, l]:
                    continue
                if dim == 3:
                    z0 = origin[2] + l * res
                    dz = max(z0 - p[2], 0.0, p[2] - (z0 + res))
                    if dx * dx + dy * dy + dz * dz >= r2:
                        continue
                return True
    return False


@njit(cache=True)
def _first_hit(points, occ, origin, res, r, lo, hi):
    """:meth:`CollisionModel.first_hit` on ``points [n, d]`` (:func:`_hits` of each, in order)."""
    for k in range(points.shape[0]):
        if _hits(points[k], occ, origin, res, r, lo, hi):
            return k
    return -1


@njit(cache=True)
def _first_hit_along(path, step, sure, sd, shape, gstrides, sd_origin, occ, origin, res, r, lo, hi):
    """:meth:`CollisionModel.first_hit_along`: the points of ``densify(path, step)[1:]`` (``path [n, d]``), made and
    tested one by one; a point whose interpolated signed distance ``sd`` (flat, cell centres at ``sd_origin``, as
    :func:`~fbnt_ompl.core.sdf._clearance`) is at least ``sure`` metres skips the cell test (see
    :data:`SURE_FREE_GRID_CELLS`), but never the border test."""
    n, d = path.shape
    p = np.empty(d)
    g = np.empty(d)
    k = -1  # index in densify(path, step)[1:]
    for s in range(n - 1):
        length = 0.0
        for a in range(d):
            length += (path[s + 1, a] - path[s, a]) ** 2
        m = max(int(math.ceil(math.sqrt(length) / step)), 1)
        for j in range(1 if s == 0 else 0, m + 1 if s == n - 2 else m):
            k += 1
            if j == m:  # the path's last point
                for a in range(d):
                    p[a] = path[n - 1, a]
            else:
                t = j / m
                for a in range(d):
                    p[a] = path[s, a] + t * (path[s + 1, a] - path[s, a])
            c = _clearance_2d(p, sd, shape, gstrides, sd_origin, res, g) if d == 2 else \
                _clearance(p, sd, shape, gstrides, sd_origin, res, g)
            if c >= sure and not _near_border(p, r, lo, hi):
                continue
            if _hits(p, occ, origin, res, r, lo, hi):
                return k
    return -1


def motion_resolution(world: GridWorld, robot_radius: float) -> float:
    """Motion-check step in metres: a quarter of the robot radius or half a cell, whichever is smaller."""
    return min(robot_radius / 4.0, world.resolution / 2.0)
