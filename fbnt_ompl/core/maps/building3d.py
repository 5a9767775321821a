"""A generated two-storey building as a triangle mesh: the 3D map of the development suite.

Not a scan of any real building. Two storeys of a 12 x 8 m box building, joined by an open stair shaft through the
floor between them, each storey split into rooms by inner walls with door openings and furnished with a pillar, a
shelf and tables on legs (a sphere robot flies under a table top). Every part is a box
(``trimesh.creation.box``); no two boxes share a vertex, so each stays its own watertight body when the mesh is
loaded (:mod:`fbnt_ompl.core.maps.mesh` fills watertight bodies). Units are metres, z up, the ground floor's top at
z = 0.

The layout is fixed by :class:`BuildingConfig`; ``seed`` only moves the furniture inside its room, so a seed gives
the same mesh on every machine. ``python -m fbnt_ompl.core.maps.building3d [OUT.obj]`` writes the shipped map.
"""

from __future__ import annotations

import logging
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fbnt_ompl.core.errors import InputError

log = logging.getLogger(__name__)

GAP = 0.001
"""Metres left between boxes that touch in the plan, so that they share no vertex and each stays watertight."""


@dataclass(frozen=True)
class BuildingConfig:
    """The generated building's dimensions, in metres."""

    length: float = 12.0
    """Outer size along x."""
    width: float = 8.0
    """Outer size along y."""
    storey: float = 2.7
    """Clear height of each storey (floor top to ceiling)."""
    slab: float = 0.2
    """Thickness of the ground slab, the floor between the storeys and the roof."""
    wall: float = 0.2
    """Thickness of the outer and inner walls."""
    door: float = 1.0
    """Width of a door opening."""
    door_height: float = 2.1
    """Height of a door opening above its floor."""
    shaft: float = 1.6
    """Side of the square stair shaft through the floor between the storeys (in the building's far corner)."""
    seed: int = 7
    """Seed of the furniture's place inside each room."""

    def check(self) -> None:
        """Raise InputError unless the parts fit inside one another."""
        if min(self.length, self.width) < 6.0:
            raise InputError(f"building {self.length} x {self.width} m: expected at least 6 m on each side")
        if not 0.05 <= self.wall <= 0.5 or not 0.05 <= self.slab <= 0.5:
            raise InputError(f"building wall {self.wall} m, slab {self.slab} m: expected 0.05 to 0.5 m each")
        if not 1.0 <= self.door_height < self.storey:
            raise InputError(f"door height {self.door_height} m: expected 1 m up to the storey's {self.storey} m")
        if not 0.5 <= self.door <= 2.0 or not 0.8 <= self.shaft <= min(self.length, self.width) / 3:
            raise InputError(f"door {self.door} m, shaft {self.shaft} m: expected a 0.5-2 m door and a shaft of "
                             f"0.8 m up to a third of the building's short side")


def _box(lo, hi):
    import trimesh

    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if np.any(hi - lo <= 0):
        raise ValueError(f"empty box {lo} - {hi}")
    return trimesh.creation.box(hi - lo, trimesh.transformations.translation_matrix((lo + hi) / 2))


def _wall_with_doors(axis: int, at: float, lo: float, hi: float, doors: list[float], cfg: BuildingConfig,
                     z0: float) -> list:
    """Boxes of an inner wall across ``axis`` (0: the wall runs along y at x = ``at``; 1: along x at y = ``at``)
    from ``lo`` to ``hi``, with a door opening centred at each of ``doors`` (a lintel above each)."""
    z1 = z0 + cfg.storey - GAP
    t = cfg.wall / 2
    cuts = [lo + GAP]
    for d in sorted(doors):
        cuts += [d - cfg.door / 2, d + cfg.door / 2]
    cuts.append(hi - GAP)

    def span(a, b, za, zb):
        if axis == 0:
            return _box((at - t, a, za), (at + t, b, zb))
        return _box((a, at - t, za), (b, at + t, zb))

    parts = [span(cuts[i], cuts[i + 1], z0 + GAP, z1) for i in range(0, len(cuts), 2)]
    parts += [span(cuts[i] + GAP, cuts[i + 1] - GAP, z0 + cfg.door_height, z1) for i in range(1, len(cuts) - 1, 2)]
    return parts


def _table(x: float, y: float, z0: float, size=(1.4, 0.8), height=0.75) -> list:
    """A table top 5 cm thick on four 8 cm legs, standing on the floor at ``z0``; ``(x, y)`` its centre."""
    hx, hy = size[0] / 2, size[1] / 2
    top = height - 0.05
    parts = [_box((x - hx, y - hy, z0 + top), (x + hx, y + hy, z0 + height))]
    for sx in (-1, 1):
        for sy in (-1, 1):
            cx, cy = x + sx * (hx - 0.08), y + sy * (hy - 0.08)
            parts.append(_box((cx - 0.04, cy - 0.04, z0 + GAP), (cx + 0.04, cy + 0.04, z0 + top - GAP)))
    return parts


def generate_building(cfg: BuildingConfig = BuildingConfig()):
    """The building's mesh (a ``trimesh.Trimesh`` of separate watertight boxes)."""
    import trimesh

    cfg.check()
    rng = np.random.default_rng(cfg.seed)
    L, W, w, s, h = cfg.length, cfg.width, cfg.wall, cfg.slab, cfg.storey
    floors = (0.0, h + s)  # top of each storey's floor
    top = floors[1] + h
    parts = [_box((0, 0, -s), (L, W, 0))]  # ground slab
    parts.append(_box((0, 0, top), (L, W, top + s)))  # roof
    # outer walls over both storeys, the slab between the storeys fitted inside them
    parts += [_box((0, 0, GAP), (L, w, top - GAP)), _box((0, W - w, GAP), (L, W, top - GAP)),
              _box((0, w + GAP, GAP), (w, W - w - GAP, top - GAP)),
              _box((L - w, w + GAP, GAP), (L, W - w - GAP, top - GAP))]
    # the floor between the storeys, open over the shaft in the far corner (x, y high)
    a, b = w + GAP, (L - w - GAP, W - w - GAP)
    sx, sy = b[0] - cfg.shaft, b[1] - cfg.shaft
    z0, z1 = h, h + s
    parts += [_box((a, a, z0), (b[0], sy, z1)), _box((a, sy + GAP, z0), (sx, b[1], z1))]
    # ground floor: a wall at x = 5 (two doors) and, east of it, a wall at y = 4 (one door)
    g = floors[0]
    parts += _wall_with_doors(0, 5.0, w, W - w, [1.8, 6.0], cfg, g)
    parts += _wall_with_doors(1, 4.0, 5.0 + w / 2, L - w, [8.0], cfg, g)
    # upper floor: a corridor wall at y = 2.6 (three doors) and room walls at x = 4 and x = 8 north of it
    u = floors[1]
    parts += _wall_with_doors(1, 2.6, w, L - w, [2.0, 6.0, 10.0], cfg, u)
    parts += _wall_with_doors(0, 4.0, 2.6 + w / 2, W - w, [], cfg, u)
    parts += _wall_with_doors(0, 8.0, 2.6 + w / 2, W - w, [], cfg, u)
    # furniture: a pillar through the ground floor's west room, a shelf, tables on legs (places jittered by seed)
    j = rng.uniform(-0.3, 0.3, size=(6, 2))
    parts.append(_box((2.3 + j[0, 0], 4.3 + j[0, 1], g + GAP), (2.7 + j[0, 0], 4.7 + j[0, 1], g + h - GAP)))
    parts.append(_box((7.0 + j[1, 0], 6.9, g + GAP), (9.0 + j[1, 0], 7.5, g + 1.8)))
    parts += _table(8.5 + j[2, 0], 2.0 + j[2, 1], g)
    parts += _table(2.0 + j[3, 0], 6.2 + j[3, 1], u)
    parts += _table(6.0 + j[4, 0], 5.5 + j[4, 1], u, size=(1.8, 0.9))
    parts.append(_box((0.5 + j[5, 0] / 2, 1.0, u + GAP), (1.1 + j[5, 0] / 2, 1.6, u + 1.2)))
    mesh = trimesh.util.concatenate(parts)
    log.info("building %g x %g x %g m: %d boxes, %d triangles", L, W, top + s, len(parts), len(mesh.faces))
    return mesh


def write_building(path: str | Path, cfg: BuildingConfig = BuildingConfig()) -> Path:
    """Write the building as an OBJ file (atomically, whatever the suffix) and return its path."""
    from fbnt_ompl.core.io import atomic_write

    path = Path(path)
    text = generate_building(cfg).export(file_type="obj")
    with atomic_write(path) as fh:
        fh.write(text)
    return path


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    from fbnt_ompl.core.shipped import data_dir

    write_building(sys.argv[1] if len(sys.argv) > 1 else data_dir("maps") / "generated" / "two_storey.obj")
