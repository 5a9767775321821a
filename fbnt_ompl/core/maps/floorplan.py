"""Seeded procedural indoor floor plans: stand-ins for the Gibson scans the paper used.

A rectangle (area and aspect from the config) is split recursively into ``rooms`` rooms, with an
optional corridor spine along its long axis. Every room boundary is a wall of ``wall_thickness``;
doors (``door_width`` wide) are cut along a random spanning tree of the room adjacency graph (plus
a door from every room that touches the corridor), so every room is reachable. Furniture rectangles
are placed away from doors and kept only when the free space of a ``check_radius`` robot stays one
connected component. The overall scale is iterated until the free area matches ``target_area``.

All lengths are in metres, areas in m^2. Generation is deterministic for a given config (seed).

Regenerate the shipped maps with ``python -m fbnt_ompl.core.maps.floorplan [OUT_DIR]``
(default ``maps/generated``).
"""

from __future__ import annotations

import logging
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy import ndimage

from fbnt_ompl.core.robot import ROBOT_RADIUS
from fbnt_ompl.core.world import GridWorld

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FloorPlanConfig:
    """Parameters of one generated floor plan (metres, m^2)."""

    target_area: float
    """Free area to reach in m^2 (walls and furniture excluded); matched within ``area_tolerance``."""
    rooms: int
    """Number of rooms (the corridor, if any, is not counted); matched exactly."""
    wall_thickness: float = 0.1
    """Thickness of interior and border walls in metres (rounded to whole cells, at least one)."""
    door_width: tuple[float, float] = (0.8, 1.0)
    """Range (min, max) of door widths in metres; each door draws a width from it."""
    corridor: bool = False
    """Whether to run a corridor spine along the long axis of the plan, with rooms on both sides."""
    corridor_width: float = 1.4
    """Width of the corridor spine in metres (only with ``corridor``)."""
    clutter: float = 0.06
    """Furniture density: fraction of each room's floor area covered by furniture rectangles (0-0.3)."""
    aspect: float | None = None
    """Long/short side ratio of the outer rectangle; None draws one in [1.1, 1.7] from the seed."""
    min_room_side: float = 2.0
    """Smallest side of a room in metres."""
    extra_doors: float = 0.15
    """Fraction of the remaining shared walls that get an extra door (loops), 0-1."""
    resolution: float = 0.05
    """Cell size of the occupancy grid in metres."""
    seed: int = 0
    """Random seed; the same config gives the same map."""
    check_radius: float = ROBOT_RADIUS
    """Robot radius in metres for the connectivity check of the free space."""
    area_tolerance: float = 0.01
    """Relative tolerance of the free-area match the scale iteration aims for."""
    max_iterations: int = 12
    """Most scale iterations before giving up on the area tolerance (the closest plan is kept)."""

    def check(self) -> None:
        """Raise ValueError when a field is out of range."""
        if not self.target_area > 0:
            raise ValueError(f"target_area {self.target_area}: expected a positive area in m^2")
        if int(self.rooms) != self.rooms or self.rooms < 1:
            raise ValueError(f"rooms {self.rooms}: expected a positive whole number")
        if self.corridor and self.rooms < 2:
            raise ValueError(f"rooms {self.rooms}: a corridor plan needs at least 2 rooms (one each side)")
        lo, hi = self.door_width
        if not 0 < lo <= hi:
            raise ValueError(f"door_width {self.door_width}: expected 0 < min <= max metres")
        if not 2 * self.check_radius < lo:
            raise ValueError(f"door_width {self.door_width}: narrower than a {self.check_radius} m robot")
        if not self.resolution > 0 or not self.wall_thickness > 0:
            raise ValueError("resolution and wall_thickness must be positive metres")
        if not 0 <= self.clutter <= 0.3:
            raise ValueError(f"clutter {self.clutter}: expected a fraction in [0, 0.3]")
        if self.aspect is not None and not self.aspect >= 1:
            raise ValueError(f"aspect {self.aspect}: expected a long/short ratio >= 1")


@dataclass(frozen=True)
class GibsonEntry:
    """One row of the paper's table of Gibson scans."""

    name: str
    """Scan name, as in the paper (capitalised)."""
    area: float
    """Free area in m^2."""
    rooms: int
    """Number of rooms."""
    seed: int
    """Fixed seed of the stand-in floor plan."""


GIBSON_TABLE: tuple[GibsonEntry, ...] = (
    GibsonEntry("Aloha", 111.74, 8, 101),
    GibsonEntry("Cabin", 155.70, 9, 102),
    GibsonEntry("Foyil", 90.20, 7, 103),
    GibsonEntry("Dalcour", 177.41, 11, 104),
    GibsonEntry("Hercules", 119.16, 8, 105),
    GibsonEntry("Badger", 144.43, 9, 106),
    GibsonEntry("Kerrtown", 124.74, 7, 107),
    GibsonEntry("Chireno", 152.69, 9, 108),
    GibsonEntry("Calavo", 239.24, 15, 109),
    GibsonEntry("Auburn", 430.31, 25, 110),
)
"""The paper's Gibson scans (name, free area m^2, rooms) with the seeds of their stand-ins."""


# --- layout in cell units -----------------------------------------------------------------------
@dataclass
class _Rect:
    """Axis-aligned rectangle in grid-line units: cells ``[x0, x1) x [y0, y1)`` of the interior plan."""

    x0: int
    y0: int
    x1: int
    y1: int
    kind: str = "room"
    doors: list = field(default_factory=list)

    @property
    def w(self) -> int:
        return self.x1 - self.x0

    @property
    def h(self) -> int:
        return self.y1 - self.y0


def _split_rooms(outer: list[_Rect], n_rooms: int, min_side: int, rng: np.random.Generator) -> list[_Rect]:
    """Split the rectangles of ``outer`` until there are ``n_rooms``: always the largest splittable one."""
    rects = list(outer)
    while len(rects) < n_rooms:
        order = sorted(range(len(rects)), key=lambda i: -rects[i].w * rects[i].h)
        for i in order:
            r = rects[i]
            long_x = r.w >= r.h
            side = r.w if long_x else r.h
            if side < 2 * min_side:
                continue
            lo = max(min_side, int(round(0.35 * side)))
            hi = min(side - min_side, int(round(0.65 * side)))
            if hi < lo:
                continue
            cut = int(rng.integers(lo, hi + 1))
            if long_x:
                a, b = _Rect(r.x0, r.y0, r.x0 + cut, r.y1), _Rect(r.x0 + cut, r.y0, r.x1, r.y1)
            else:
                a, b = _Rect(r.x0, r.y0, r.x1, r.y0 + cut), _Rect(r.x0, r.y0 + cut, r.x1, r.y1)
            rects[i:i + 1] = [a, b]
            break
        else:
            raise ValueError(f"cannot fit {n_rooms} rooms of side >= {min_side} cells; plan too small")
    return rects


def _shared_wall(a: _Rect, b: _Rect):
    """The wall segment two rectangles share: (axis, line, lo, hi) or None.

    ``axis`` 0: a vertical wall at x = line spanning y in [lo, hi); 1: horizontal at y = line.
    """
    if a.x1 == b.x0 or b.x1 == a.x0:
        line = a.x1 if a.x1 == b.x0 else a.x0
        lo, hi = max(a.y0, b.y0), min(a.y1, b.y1)
        return (0, line, lo, hi) if hi > lo else None
    if a.y1 == b.y0 or b.y1 == a.y0:
        line = a.y1 if a.y1 == b.y0 else a.y0
        lo, hi = max(a.x0, b.x0), min(a.x1, b.x1)
        return (1, line, lo, hi) if hi > lo else None
    return None


class _Grid:
    """Occupancy in cells with the plan interior offset by the border wall."""

    def __init__(self, nx: int, ny: int, t: int):
        self.t = t
        self.off = t  # plan grid line 0 lies at cell index ``off``, after the border wall cells [0, t)
        self.occ = np.zeros((nx + 2 * t, ny + 2 * t), dtype=bool)
        self.occ[:t, :] = self.occ[-t:, :] = True  # solid border wall
        self.occ[:, :t] = self.occ[:, -t:] = True

    def wall(self, axis: int, line: int, lo: int, hi: int, value: bool = True) -> None:
        """Set a wall (or a door, ``value`` False) centred on grid line ``line`` over [lo, hi)."""
        t, o = self.t, self.off
        a0 = line + o - t // 2
        a1 = a0 + t
        # extend along the wall by half a thickness so corners close
        b0, b1 = lo + o - (t // 2 if value else 0), hi + o + ((t - t // 2) if value else 0)
        if axis == 0:
            self.occ[max(a0, 0):a1, max(b0, 0):b1] = value
        else:
            self.occ[max(b0, 0):b1, max(a0, 0):a1] = value


def _robot_components(occ: np.ndarray, radius_cells: float):
    """Labels and count of the 8-connected free space of a disc robot (border counts as wall)."""
    pad = np.pad(occ, 1, constant_values=True)
    d = ndimage.distance_transform_edt(~pad) - 0.5
    free = (d >= radius_cells)[1:-1, 1:-1]
    return ndimage.label(free, structure=np.ones((3, 3), bool))


def _layout(cfg: FloorPlanConfig, scale: float, rng: np.random.Generator):
    """One plan at ``scale`` (short side of the outer rectangle, metres).

    Returns ``(occupied [nx, ny], rooms, doors, (nx, ny, wall cells))``; doors are
    ``(axis, line, c0, c1)`` in plan cells. Raises ValueError when the rooms or doors do not fit.
    """
    res = cfg.resolution
    t = max(1, int(round(cfg.wall_thickness / res)))
    aspect = cfg.aspect if cfg.aspect is not None else float(rng.uniform(1.1, 1.7))
    ny = max(4, int(round(scale / res)))
    nx = max(4, int(round(scale * aspect / res)))
    min_side = int(round(cfg.min_room_side / res))

    if cfg.corridor:
        cw = int(round(cfg.corridor_width / res)) + t
        c0 = int(round(ny / 2 - cw / 2 + rng.uniform(-0.1, 0.1) * ny))
        corridor = _Rect(0, c0, nx, c0 + cw, kind="corridor")
        strips = [_Rect(0, 0, nx, c0), _Rect(0, c0 + cw, nx, ny)]
        # split each strip across its length first so rooms face the corridor
        rooms = _split_rooms(strips, cfg.rooms, min_side, rng)
        spaces = rooms + [corridor]
    else:
        rooms = _split_rooms([_Rect(0, 0, nx, ny)], cfg.rooms, min_side, rng)
        spaces = rooms

    g = _Grid(nx, ny, t)
    for r in spaces:
        for axis, line, lo, hi in ((0, r.x0, r.y0, r.y1), (0, r.x1, r.y0, r.y1),
                                   (1, r.y0, r.x0, r.x1), (1, r.y1, r.x0, r.x1)):
            g.wall(axis, line, lo, hi)

    # door candidates: shared walls long enough for the widest door plus corner margins
    dmin, dmax = (int(round(w / res)) for w in cfg.door_width)
    margin = t + int(round(0.25 / res))
    edges = []
    for i in range(len(spaces)):
        for j in range(i + 1, len(spaces)):
            s = _shared_wall(spaces[i], spaces[j])
            if s is not None and s[3] - s[2] >= dmax + 2 * margin:
                edges.append((i, j, s))
    # random spanning tree (Kruskal); corridor edges first so rooms open onto it
    is_corr = [r.kind == "corridor" for r in spaces]
    keys = rng.random(len(edges)) + np.array([0.0 if (is_corr[i] or is_corr[j]) else 1.0 for i, j, _ in edges])
    parent = list(range(len(spaces)))

    def find(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    chosen = []
    rest = []
    for e in np.argsort(keys, kind="stable"):
        i, j, s = edges[e]
        ri, rj = find(i), find(j)
        if ri != rj:
            parent[ri] = rj
            chosen.append(edges[e])
        else:
            rest.append(edges[e])
    if len({find(k) for k in range(len(spaces))}) != 1:
        raise ValueError("room adjacency graph is not connected (walls too short for doors)")
    for e in rest:
        i, j, _ = e
        if is_corr[i] or is_corr[j] or rng.random() < cfg.extra_doors:
            chosen.append(e)

    doors = []  # (axis, line, c0, c1) in plan cells
    for i, j, (axis, line, lo, hi) in chosen:
        w = int(rng.integers(dmin, dmax + 1))
        start = int(rng.integers(lo + margin, hi - margin - w + 1))
        g.wall(axis, line, start, start + w, value=False)
        doors.append((axis, line, start, start + w))
        spaces[i].doors.append(doors[-1])
        spaces[j].doors.append(doors[-1])

    rc = cfg.check_radius / res
    _, n = _robot_components(g.occ, rc)
    if n != 1:
        raise ValueError(f"plan without furniture has {n} free components for a {cfg.check_radius} m robot")

    # keep-out zones around doors (plan cells, both sides)
    keep = np.zeros_like(g.occ)
    reach = int(round(1.0 / res))
    o = g.off
    for axis, line, c0, c1 in doors:
        if axis == 0:
            keep[max(line + o - reach, 0):line + o + reach, max(c0 + o - margin, 0):c1 + o + margin] = True
        else:
            keep[max(c0 + o - margin, 0):c1 + o + margin, max(line + o - reach, 0):line + o + reach] = True

    _furnish(g, rooms, keep, cfg, rng)
    return g.occ, rooms, doors, (nx, ny, t)


def _furnish(g: _Grid, rooms: list[_Rect], keep: np.ndarray, cfg: FloorPlanConfig, rng: np.random.Generator) -> None:
    """Place furniture rectangles in each room; drop pieces that would split the free space."""
    if cfg.clutter <= 0:
        return
    res, t, o = cfg.resolution, g.t, g.off
    rc = cfg.check_radius / res
    lo_c, hi_c = int(round(0.4 / res)), int(round(1.6 / res))
    for r in rooms:
        # room interior in grid cells (inside the walls)
        ix0, ix1 = r.x0 + o + (t - t // 2), r.x1 + o - t // 2
        iy0, iy1 = r.y0 + o + (t - t // 2), r.y1 + o - t // 2
        goal = cfg.clutter * (ix1 - ix0) * (iy1 - iy0)
        placed = 0
        pieces = []
        for _ in range(40):
            if placed >= goal:
                break
            w = int(rng.integers(lo_c, hi_c + 1))
            h = int(rng.integers(lo_c, max(lo_c, hi_c // 2) + 1))
            if rng.random() < 0.5:
                w, h = h, w
            if w >= (ix1 - ix0) - 2 * lo_c or h >= (iy1 - iy0) - 2 * lo_c:
                continue
            if rng.random() < 0.7:  # against a wall: flush, no gap
                side = int(rng.integers(4))
                if side == 0:
                    x, y = ix0, int(rng.integers(iy0, iy1 - h + 1))
                elif side == 1:
                    x, y = ix1 - w, int(rng.integers(iy0, iy1 - h + 1))
                elif side == 2:
                    x, y = int(rng.integers(ix0, ix1 - w + 1)), iy0
                else:
                    x, y = int(rng.integers(ix0, ix1 - w + 1)), iy1 - h
            else:  # free standing, clear of the walls by a robot diameter
                gap = int(np.ceil(2 * rc)) + 2
                if ix1 - ix0 - w - 2 * gap < 1 or iy1 - iy0 - h - 2 * gap < 1:
                    continue
                x = int(rng.integers(ix0 + gap, ix1 - w - gap + 1))
                y = int(rng.integers(iy0 + gap, iy1 - h - gap + 1))
            box = (slice(x, x + w), slice(y, y + h))
            if keep[box].any() or g.occ[box].any():
                continue
            g.occ[box] = True
            pieces.append(box)
            placed += w * h
        # one connectivity check per room; drop the last pieces until the free space is whole again
        while pieces and _robot_components(g.occ, rc)[1] != 1:
            g.occ[pieces.pop()] = False


def generate_floorplan(cfg: FloorPlanConfig, name: str = "floorplan") -> GridWorld:
    """Generate a floor plan whose free area matches ``cfg.target_area`` (m^2) with ``cfg.rooms`` rooms.

    The plan's short side is rescaled until the free area is within ``cfg.area_tolerance``; every
    iteration restarts the random stream from ``cfg.seed``, so the topology stays the same. Raises
    ValueError when the config cannot be met.
    """
    cfg.check()
    res = cfg.resolution
    best = None
    aspect0 = cfg.aspect if cfg.aspect is not None else 1.4
    scale = float(np.sqrt(cfg.target_area * 1.12 / aspect0))
    for it in range(cfg.max_iterations):
        rng = np.random.default_rng(cfg.seed)
        occ, rooms, doors, (nx, ny, t) = _layout(cfg, scale, rng)
        area = float((~occ).sum()) * res * res
        err = area / cfg.target_area - 1
        log.debug("floor plan %s it %d: scale %.3f m, free %.2f m^2 (%+.2f%%)", name, it, scale, area, 100 * err)
        if best is None or abs(err) < abs(best[0]):
            best = (err, occ, rooms, doors, area, scale)
        if abs(err) <= cfg.area_tolerance:
            break
        scale *= float(np.sqrt(cfg.target_area / area))
    err, occ, rooms, doors, area, scale = best
    if abs(err) > 0.03:
        log.warning("floor plan %s: free area %.2f m^2 is %+.1f%% off the target %.2f", name, area, 100 * err,
                    cfg.target_area)
    _, n = _robot_components(occ, cfg.check_radius / res)
    if n != 1:  # cannot happen: furniture is only kept when the free space stays whole
        raise RuntimeError(f"floor plan {name}: {n} free components for a {cfg.check_radius} m robot")
    door_widths = [round((c1 - c0) * res, 3) for _, _, c0, c1 in doors]
    return GridWorld(
        occupied=occ,
        resolution=res,
        origin=np.zeros(2),
        name=name,
        source=f"fbnt_ompl.core.maps.floorplan seed={cfg.seed} rooms={cfg.rooms} target_area={cfg.target_area}",
        meta={
            "rooms": len(rooms),
            "target_area": cfg.target_area,
            "seed": cfg.seed,
            "free_area": round(area, 3),
            "doors": len(doors),
            "door_widths": door_widths,
            "corridor": cfg.corridor,
            "scale": round(scale, 4),
        },
    )


def gibson_entry(name: str) -> GibsonEntry:
    """The table row of a Gibson scan name (case-insensitive); ValueError for an unknown name."""
    for e in GIBSON_TABLE:
        if e.name.lower() == name.lower():
            return e
    raise ValueError(f"unknown Gibson scan '{name}' (known: {', '.join(e.name for e in GIBSON_TABLE)})")


def gibson_config(name: str, **overrides) -> FloorPlanConfig:
    """The generator config of a Gibson stand-in: its table area and rooms, fixed seed (fields overridable)."""
    e = gibson_entry(name)
    cfg = FloorPlanConfig(target_area=e.area, rooms=e.rooms, seed=e.seed, corridor=e.rooms >= 11)
    return replace(cfg, **overrides) if overrides else cfg


def generate_gibson_like(name: str, **overrides) -> GridWorld:
    """A generated floor plan standing in for the Gibson scan ``name`` (e.g. "Aloha")."""
    e = gibson_entry(name)
    world = generate_floorplan(gibson_config(name, **overrides), name=e.name.lower())
    world.meta["stand_in_for"] = f"Gibson {e.name}"
    return world


def write_gibson_like(out_dir: str | Path) -> list[Path]:
    """Write all ten Gibson stand-ins as ROS map_server YAML+PGM (``<name>.yaml``) into ``out_dir``."""
    from fbnt_ompl.core.maps.ros import save_ros_map

    out = Path(out_dir)
    paths = []
    for e in GIBSON_TABLE:
        w = generate_gibson_like(e.name)
        p = out / f"{e.name.lower()}.yaml"
        save_ros_map(w, p)
        log.info("%s: %.2f m^2 free (target %.2f), %d rooms, %s cells -> %s", e.name, w.free_area, e.area,
                 w.meta["rooms"], w.occupied.shape, p)
        paths.append(p)
    return paths


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    from fbnt_ompl.core.shipped import data_dir

    default = data_dir("maps") / "generated"
    write_gibson_like(sys.argv[1] if len(sys.argv) > 1 else default)
