"""The world a robot plans in: an occupancy grid (2D or 3D) with its metric frame.

Axis convention: ``occupied[ix, iy]`` (or ``[ix, iy, iz]``) with index 0 at the lower
corner ``origin``; cell ``i`` along an axis spans ``[origin + i*res, origin + (i+1)*res)``
in metres. Image rows (top row = max y) are flipped by the loaders, so the arrays here
follow the coordinates. Plot with ``occupied.T`` and ``origin="lower"``.

Every world is checked when it is made: at least one cell per axis, a finite cell size in
[``MIN_RESOLUTION``, ``MAX_RESOLUTION``] metres and all of the map within ``MAX_COORDINATE`` metres of
0 on every axis. Values outside these (inf, NaN, 1e300) would otherwise reach FCL, which crashes
on them. A bad value raises :class:`~fbnt_ompl.core.errors.InputError`.
"""

from __future__ import annotations

import hashlib
import logging
from dataclasses import dataclass, field
from functools import cached_property
from typing import Optional

import numpy as np
from scipy import ndimage

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.io import atomic_write, cache_dir, prune_cache

log = logging.getLogger(__name__)


MIN_RESOLUTION = 1e-4
"""Smallest accepted cell size in metres."""
MAX_RESOLUTION = 1e3
"""Largest accepted cell size in metres."""
MAX_COORDINATE = 1e6
"""Largest accepted |coordinate| in metres of any map corner (origin and origin + extent)."""


def check_resolution(value, what: str = "resolution") -> float:
    """``value`` as a float if it is a finite cell size in [MIN_RESOLUTION, MAX_RESOLUTION] metres.

    Otherwise raises InputError; ``what`` starts the message (e.g. ``"m.yaml: resolution"``).
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} {value!r}: expected a number of metres") from None
    if not (np.isfinite(v) and MIN_RESOLUTION <= v <= MAX_RESOLUTION):
        raise InputError(f"{what} {value!r}: expected a finite cell size between {MIN_RESOLUTION:g} and "
                         f"{MAX_RESOLUTION:g} m")
    return v


def check_coordinates(values, what: str = "origin") -> np.ndarray:
    """``values`` as a float array if every entry is finite and within MAX_COORDINATE metres of 0.

    Otherwise raises InputError; ``what`` starts the message (e.g. ``"m.yaml: origin"``).
    """
    try:
        v = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{what} {values!r}: expected numbers (metres)") from None
    if not np.all(np.isfinite(v) & (np.abs(v) <= MAX_COORDINATE)):
        shown = v.tolist() if v.size <= 4 else values
        raise InputError(f"{what} {shown}: expected finite coordinates within {MAX_COORDINATE:g} m of 0")
    return v


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


SDG_CACHE_CELLS = 1_000_000
"""Grids of at least this many cells keep their :attr:`GridWorld.signed_distance_grid` in the cache folder
(:func:`fbnt_ompl.core.io.cache_dir` 'grids'), keyed by the occupancy's content: a 3D planning grid's two distance
transforms take most of a plan process's start-up (0.8 s for the 3.0 M voxels of two_storey's)."""
SDG_CACHE_KEEP = 16
"""Most distance grids kept in the cache (the least recently written go first)."""


def _sdg_cache_path(world) -> "Path | None":
    """Where the distance grid of ``world``'s occupancy is cached (None: no cache folder)."""
    folder = cache_dir("grids")
    if folder is None:
        return None
    h = hashlib.sha256()
    h.update(np.asarray(world.occupied.shape, np.int64).tobytes())
    h.update(np.float64(world.resolution).tobytes())
    h.update(np.packbits(np.ascontiguousarray(world.occupied, dtype=bool)).tobytes())
    return folder / f"{h.hexdigest()}.npy"


def _write_sdg_cache(path, sd: np.ndarray) -> None:
    """Write a distance grid to the cache (atomically; a cache that cannot be written is skipped)."""
    try:
        with atomic_write(path, "wb") as fh:
            np.save(fh, sd, allow_pickle=False)
        prune_cache(path.parent, "*.npy", SDG_CACHE_KEEP)
    except OSError as exc:
        log.debug("distance grid cache not written (%s)", exc)


@dataclass
class GridWorld:
    """An occupancy grid in metres; unknown cells are stored as occupied unless asked otherwise."""

    occupied: np.ndarray
    """Boolean occupancy, ``[nx, ny]`` or ``[nx, ny, nz]``; True = not free (occupied or unknown)."""
    resolution: float
    """Cell size in metres."""
    origin: np.ndarray
    """Metric coordinates of the lower corner of cell 0, in metres, shape ``[d]``."""
    name: str = "map"
    """Short name used in listings and plots."""
    source: str = ""
    """Where the map came from (file path, generator and seed, ...)."""
    mesh: Optional[object] = None
    """For 3D worlds loaded from a mesh: the ``trimesh.Trimesh`` FCL collides with."""
    meta: dict = field(default_factory=dict)
    """Free-form extra facts (license, room count, ...)."""

    def __post_init__(self) -> None:
        # the messages start with the map's file (or name): the loaders pass source=path
        label = self.source or self.name
        self.occupied = np.ascontiguousarray(self.occupied, dtype=bool)
        self.origin = np.asarray(self.origin, dtype=float).reshape(-1)
        if self.occupied.ndim not in (2, 3):
            raise InputError(f"{label}: occupancy must be 2D or 3D, got shape {self.occupied.shape}")
        if min(self.occupied.shape) == 0:
            raise InputError(f"{label}: empty grid of shape {self.occupied.shape}; expected at least one cell per axis")
        if self.origin.shape != (self.occupied.ndim,):
            raise InputError(f"{label}: origin {self.origin.tolist()} does not match a {self.occupied.ndim}D grid")
        self.resolution = check_resolution(self.resolution, f"{label}: resolution")
        check_coordinates(self.origin, f"{label}: origin")
        far = self.origin + np.array(self.occupied.shape) * self.resolution
        if not np.all(np.abs(far) <= MAX_COORDINATE):
            raise InputError(f"{label}: the map reaches {far.tolist()} m (origin {self.origin.tolist()}, "
                             f"{self.occupied.shape} cells of {self.resolution:g} m); expected all of it within "
                             f"{MAX_COORDINATE:g} m of 0")

    # --- frame -------------------------------------------------------------------------
    @property
    def dim(self) -> int:
        """Number of spatial dimensions (2 or 3)."""
        return self.occupied.ndim

    @cached_property
    def lo(self) -> np.ndarray:
        """Lower bounds in metres, ``[d]`` (read-only)."""
        return _frozen(self.origin.copy())

    @cached_property
    def hi(self) -> np.ndarray:
        """Upper bounds in metres, ``[d]`` (read-only)."""
        return _frozen(self.origin + np.array(self.occupied.shape) * self.resolution)

    @property
    def extent(self) -> np.ndarray:
        """Size of the map in metres, ``[d]``."""
        return np.array(self.occupied.shape) * self.resolution

    @property
    def free_area(self) -> float:
        """Free area (m^2) or volume (m^3)."""
        return float((~self.occupied).sum()) * self.resolution**self.dim

    def cell_centres(self) -> np.ndarray:
        """Centres of all cells in metres, ``[*shape, d]``."""
        axes = [self.origin[k] + (np.arange(n) + 0.5) * self.resolution for k, n in enumerate(self.occupied.shape)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)

    def to_cell(self, points: np.ndarray) -> np.ndarray:
        """Integer cell indices of metric points ``[N, d]`` (not clipped)."""
        return np.floor((np.asarray(points, float) - self.origin) / self.resolution).astype(np.int64)

    def in_bounds(self, points: np.ndarray) -> np.ndarray:
        """Whether each point ``[N, d]`` lies inside the map bounds, ``[N]``."""
        p = np.atleast_2d(np.asarray(points, float))
        return np.all((p >= self.lo) & (p <= self.hi), axis=1)

    def is_occupied_cell(self, points: np.ndarray) -> np.ndarray:
        """Whether the cell under each point is not free (out of bounds counts as occupied), ``[N]``."""
        idx = self.to_cell(np.atleast_2d(points))
        shape = np.array(self.occupied.shape)
        inside = np.all((idx >= 0) & (idx < shape), axis=1)
        out = np.ones(len(idx), dtype=bool)
        ii = np.clip(idx[inside], 0, shape - 1)
        out[inside] = self.occupied[tuple(ii.T)]
        return out

    def fingerprint(self) -> str:
        """SHA-256 of occupancy, shape, resolution and origin: identifies the map a model was trained on."""
        h = hashlib.sha256()
        h.update(np.packbits(self.occupied).tobytes())
        h.update(str(self.occupied.shape).encode())
        h.update(np.float64(self.resolution).tobytes())
        h.update(self.origin.astype(np.float64).tobytes())
        return h.hexdigest()

    def refined(self, factor: int) -> "GridWorld":
        """The same world on cells ``factor`` times smaller per axis (each cell split into factor^d)."""
        if factor == 1:
            return self
        occ = self.occupied
        for axis in range(self.dim):
            occ = np.repeat(occ, factor, axis=axis)
        return GridWorld(occ, self.resolution / factor, self.origin, name=self.name, source=self.source,
                         mesh=self.mesh, meta=dict(self.meta))

    def planning_grid(self, robot_radius: float) -> "GridWorld":
        """This world refined so one cell is at most half the robot radius (metres); itself if already fine
        (or for a point robot, radius 0)."""
        if robot_radius <= 0:
            return self
        factor = max(1, int(np.ceil(self.resolution / (0.5 * robot_radius) - 1e-9)))
        cache = self.__dict__.setdefault("_refined", {})  # one refined grid (and its distance grid) per factor
        if factor not in cache:
            cache[factor] = self.refined(factor)
        return cache[factor]

    def robot_free_mask(self, robot_radius: float) -> np.ndarray:
        """Cells of this grid whose centre keeps the robot clear, with half a cell of margin.

        The distance grid agrees with the FCL model to within half a cell, so these cells are
        collision-free in FCL too.
        """
        return self.signed_distance_grid >= robot_radius + 0.5 * self.resolution

    # --- distance to obstacles -------------------------------------------------------------
    @cached_property
    def signed_distance_grid(self) -> np.ndarray:
        """Signed distance in metres at cell centres to the boundary of the nearest non-free cell.

        Positive in free cells, negative inside obstacles. The map border counts as an obstacle
        (the collision model puts walls there too). Shape as ``occupied``.
        """
        big = self.occupied.size >= SDG_CACHE_CELLS
        path = _sdg_cache_path(self) if big else None
        if path is not None and path.is_file():
            try:
                sd = np.load(path, allow_pickle=False)
                if sd.shape == self.occupied.shape and sd.dtype == np.float64:
                    return sd
            except (OSError, ValueError) as exc:
                log.debug("distance grid cache %s unreadable (%s): computing it", path.name, exc)
        occ = np.pad(self.occupied, 1, constant_values=True)
        d_free = ndimage.distance_transform_edt(~occ) * self.resolution  # centre-to-centre, free cells
        d_occ = ndimage.distance_transform_edt(occ) * self.resolution  # inside obstacles
        sd = np.where(occ, -(d_occ - 0.5 * self.resolution), d_free - 0.5 * self.resolution)
        inner = tuple(slice(1, -1) for _ in range(self.dim))
        sd = np.ascontiguousarray(sd[inner])
        if path is not None:
            _write_sdg_cache(path, sd)
        return sd

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance to obstacles in metres for many points ``[N, d]`` -> ``[N]``.

        Linear interpolation of :attr:`signed_distance_grid`; agrees with the FCL model to within
        one cell. Points outside the map get the distance of the nearest border cell minus how far
        outside they are.
        """
        p = np.atleast_2d(np.asarray(points, float))
        coords = ((p - self.origin) / self.resolution - 0.5).T  # [d, N] in cell-centre units
        d = ndimage.map_coordinates(self.signed_distance_grid, coords, order=1, mode="nearest")
        outside = np.maximum(self.lo - p, 0) + np.maximum(p - self.hi, 0)
        return d - np.linalg.norm(outside, axis=1)

    def free_for_robot(self, robot_radius: float) -> np.ndarray:
        """Cells whose centre keeps the robot disc/sphere clear of obstacles (by the distance grid, no margin)."""
        return self.signed_distance_grid >= robot_radius

    def components(self, robot_radius: float) -> np.ndarray:
        """Connected components (8/26-connected) of :meth:`robot_free_mask`; 0 marks blocked cells."""
        structure = np.ones((3,) * self.dim, dtype=bool)
        labels, _ = ndimage.label(self.robot_free_mask(robot_radius), structure=structure)
        return labels

    def summary(self) -> dict:
        """Name, extent in metres, free area and source, for listings."""
        return {
            "name": self.name,
            "dim": self.dim,
            "extent_m": [round(float(e), 3) for e in self.extent],
            "resolution_m": self.resolution,
            "free_area": round(self.free_area, 2),
            "source": self.source,
        }
