"""Shipped maps by name, and resolving a CLI ``MAP`` argument (a shipped name or a file path)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from fbnt_ompl.core.shipped import data_dir
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.world import GridWorld, check_resolution

MAPS_DIR = data_dir("maps")
"""Folder of the shipped maps (:func:`fbnt_ompl.core.shipped.data_dir`: the package data of a wheel, the checkout's
``maps/``; override with ``FBNT_MAPS_DIR`` or ``FBNT_OMPL_DATA``)."""


@dataclass(frozen=True)
class ShippedMap:
    """A map that ships in ``maps/``."""

    name: str
    """Name used on the command line."""
    path: str
    """File relative to ``maps/``."""
    source: str
    """Origin and license, in short (full notes in ``maps/SOURCES.md``)."""
    cell_size: float = 1.0
    """Cell size in metres for Moving AI grids (ignored for other formats)."""


GIBSON_LIKE = ("aloha", "cabin", "foyil", "dalcour", "hercules", "badger", "kerrtown", "chireno", "calavo", "auburn")

SHIPPED: tuple[ShippedMap, ...] = (
    ShippedMap("small_house", "real/small_house.yaml", "AWS RoboMaker small house SLAM map, Apache-2.0"),
    ShippedMap("willow_garage", "real/willow-2010-02-18-0.10.yaml", "Willow Garage office (turtlebot_apps), BSD"),
    ShippedMap("depot", "real/depot.yaml", "Nav2 depot (navigation2), Apache-2.0"),
    ShippedMap("building_31", "real/building_31.yaml", "MIT building 31 SLAM map (mit-racecar/racecar_simulator), MIT"),
    ShippedMap("atkinson_1f", "real/ucsd_atkinson_1f_full_tuned.yaml",
               "UCSD Atkinson Hall 1F SLAM map (mit-racecar/racecar_simulator), MIT"),
    ShippedMap("smoothers_world", "real/smoothers_world.yaml", "Nav2 smoother benchmark world (navigation2), Apache-2.0"),
    ShippedMap("room-32-32-4", "movingai/room-32-32-4.map", "Moving AI Lab benchmark, ODC-By", cell_size=1.0),
    ShippedMap("room-64-64-8", "movingai/room-64-64-8.map", "Moving AI Lab benchmark, ODC-By", cell_size=1.0),
    ShippedMap("den520d", "movingai/den520d.map", "Moving AI Lab benchmark (Dragon Age: Origins), ODC-By", cell_size=0.5),
) + tuple(
    ShippedMap(n, f"generated/{n}.yaml", "generated floor plan (fbnt_ompl.core.maps.floorplan), Gibson-like stand-in")
    for n in GIBSON_LIKE
) + (
    ShippedMap("two_storey", "generated/two_storey.obj",
               "generated two-storey building mesh (fbnt_ompl.core.maps.building3d), 3D; not a scan"),
)


def shipped(name: str) -> ShippedMap | None:
    """The shipped map called ``name``, or None."""
    for m in SHIPPED:
        if m.name == name:
            return m
    return None


def load_map(spec: str | os.PathLike, cell_size: float | None = None, slice_height: float | None = None,
             unknown_is_free: bool = False, mesh_resolution: float | None = None) -> GridWorld:
    """Load a shipped map by name, or a file: ``.yaml`` (ROS), ``.map`` (Moving AI), ``.obj/.stl/.ply`` (mesh).

    ``cell_size`` sets the metres per Moving AI cell (None: the shipped map's own, else 1 m; any value given
    must be a valid cell size, even for formats that ignore it); ``slice_height`` turns a mesh into the 2D
    slice at that height (in metres); ``mesh_resolution`` is the voxel/pixel size in metres used for a mesh's grid.
    """
    if cell_size is not None:
        cell_size = check_resolution(cell_size, "cell size")
    entry = shipped(str(spec))
    if entry is not None:
        path = MAPS_DIR / entry.path
        if not path.exists():
            raise InputError(f"shipped map '{spec}' is missing its file {path}")
        world = _load_file(path, entry.cell_size if cell_size is None else cell_size, slice_height, unknown_is_free,
                           mesh_resolution)
        world.name = entry.name
        world.meta["shipped_source"] = entry.source
        if entry.name in GIBSON_LIKE:
            from fbnt_ompl.core.maps.floorplan import gibson_entry

            world.meta["rooms"] = gibson_entry(entry.name).rooms
        return world
    path = Path(spec)
    if not path.exists():
        names = ", ".join(m.name for m in SHIPPED)
        raise InputError(f"map '{spec}': no such file and not a shipped map (shipped: {names})")
    return _load_file(path, 1.0 if cell_size is None else cell_size, slice_height, unknown_is_free, mesh_resolution)


def _load_file(path: Path, cell_size: float, slice_height, unknown_is_free: bool, mesh_resolution) -> GridWorld:
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        from fbnt_ompl.core.maps.ros import load_ros_map

        return load_ros_map(path, unknown_is_free=unknown_is_free)
    if suffix == ".map":
        from fbnt_ompl.core.maps.movingai import load_movingai_map

        return load_movingai_map(path, cell_size=cell_size)
    if suffix in (".obj", ".stl", ".ply", ".off", ".glb"):
        from fbnt_ompl.core.maps.mesh import load_mesh_world

        return load_mesh_world(path, resolution=mesh_resolution, slice_height=slice_height)
    raise InputError(f"{path}: unknown map format '{suffix}' (expected .yaml, .map, .obj, .stl or .ply)")


def list_maps() -> list[dict]:
    """Summary (name, extent, free area, source) of every shipped map that is present."""
    rows = []
    for m in SHIPPED:
        if (MAPS_DIR / m.path).exists():
            w = load_map(m.name)
            rows.append({**w.summary(), "source": m.source})
    return rows
