"""ROS ``map_server`` maps: a YAML file plus a PGM/PNG image.

Reads ``image``, ``resolution``, ``origin`` [x, y, yaw], ``negate``, ``occupied_thresh``,
``free_thresh`` and the optional ``mode`` (trinary, scale, raw), as map_server does. A pixel's
occupancy is ``p = (255 - v)/255`` (``v/255`` with ``negate``); ``p > occupied_thresh`` is occupied,
``p < free_thresh`` free, anything between unknown. In ``raw`` mode the pixel value is the occupancy
in percent (0-100; larger values are unknown).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError

from fbnt_ompl.errors import InputError
from fbnt_ompl.world import GridWorld

MODES = ("trinary", "scale", "raw")


def _number(cfg: dict, key: str, path: Path, default=None) -> float:
    if key not in cfg:
        if default is None:
            raise InputError(f"{path}: missing key '{key}' (a ROS map_server YAML needs it)")
        return default
    try:
        return float(cfg[key])
    except (TypeError, ValueError):
        raise InputError(f"{path}: '{key}' is {cfg[key]!r}, expected a number") from None


def read_ros_image(image_path: Path) -> np.ndarray:
    """Grey values ``[rows, cols]`` (row 0 = top) and alpha (or None) of a map image."""
    try:
        with Image.open(image_path) as im:
            im.load()
            arr = np.asarray(im)
    except FileNotFoundError:
        raise InputError(f"{image_path}: map image not found") from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise InputError(f"{image_path}: not a readable PGM/PNG image ({exc})") from None
    if arr.ndim == 3:
        colour = arr[..., :3] if arr.shape[2] >= 3 else arr[..., :1]
        arr = colour.astype(float).mean(axis=2)
    return arr.astype(float)


def load_ros_map(yaml_path: str | os.PathLike, unknown_is_free: bool = False, name: str | None = None) -> GridWorld:
    """Load a map_server YAML+image as a :class:`GridWorld`; unknown cells are not free unless asked."""
    path = Path(yaml_path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError(f"{path}: map file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read map YAML ({exc})") from None
    try:
        cfg = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: malformed YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(cfg, dict):
        raise InputError(f"{path}: expected a ROS map_server YAML mapping with image, resolution, origin, ...")
    if "image" not in cfg or not isinstance(cfg["image"], str):
        raise InputError(f"{path}: missing key 'image' (the PGM/PNG file name)")
    resolution = _number(cfg, "resolution", path)
    if resolution <= 0:
        raise InputError(f"{path}: resolution {resolution} must be a positive number of metres per pixel")
    origin = cfg.get("origin")
    if not isinstance(origin, (list, tuple)) or len(origin) < 2:
        raise InputError(f"{path}: 'origin' is {origin!r}, expected [x, y, yaw]")
    try:
        origin = [float(v) for v in origin]
    except (TypeError, ValueError):
        raise InputError(f"{path}: 'origin' is {cfg['origin']!r}, expected numbers [x, y, yaw]") from None
    if len(origin) > 2 and abs(origin[2]) > 1e-9:
        raise InputError(f"{path}: origin yaw {origin[2]} is not supported (rotate the map so yaw is 0)")
    negate = int(_number(cfg, "negate", path, default=0.0))
    occ_t = _number(cfg, "occupied_thresh", path, default=0.65)
    free_t = _number(cfg, "free_thresh", path, default=0.196)
    if not (0 <= free_t <= occ_t <= 1):
        raise InputError(f"{path}: thresholds free_thresh={free_t}, occupied_thresh={occ_t}: expected 0 <= free <= occupied <= 1")
    mode = cfg.get("mode", "trinary")
    if mode not in MODES:
        raise InputError(f"{path}: mode {mode!r}, expected one of {', '.join(MODES)}")

    grey = read_ros_image(path.parent / cfg["image"])  # [rows, cols], row 0 = top
    if mode == "raw":
        p = grey / 100.0
        unknown = grey > 100
    else:
        p = grey / 255.0 if negate else (255.0 - grey) / 255.0
        unknown = np.zeros_like(p, dtype=bool)
    occupied = (p > occ_t) & ~unknown  # raw values > 100 are unknown, not occupied
    free = (p < free_t) & ~unknown & ~occupied
    blocked = ~free if not unknown_is_free else occupied
    grid = np.flipud(blocked).T  # -> [x, y] with y up
    return GridWorld(
        occupied=grid,
        resolution=resolution,
        origin=np.array(origin[:2]),
        name=name or path.stem,
        source=str(path),
        meta={"format": "ros", "mode": mode},
    )


def save_ros_map(world: GridWorld, yaml_path: str | os.PathLike) -> None:
    """Write a 2D world as map_server YAML + PGM (occupied 0, free 254), atomically."""
    from fbnt_ompl.io import atomic_write

    path = Path(yaml_path)
    pgm = path.with_suffix(".pgm")
    img = np.where(np.flipud(world.occupied.T), 0, 254).astype(np.uint8)
    with atomic_write(pgm, "wb") as fh:
        Image.fromarray(img, mode="L").save(fh, format="PPM")
    cfg = {
        "image": pgm.name,
        "resolution": float(world.resolution),
        "origin": [float(world.origin[0]), float(world.origin[1]), 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        "mode": "trinary",
    }
    with atomic_write(path, "w") as fh:
        yaml.safe_dump(cfg, fh, sort_keys=False)
