"""ROS ``map_server`` maps: a YAML file plus a PGM/PNG image.

Reads ``image``, ``resolution``, ``origin`` [x, y, yaw], ``negate``, ``occupied_thresh``,
``free_thresh`` and the optional ``mode`` (trinary, scale, raw), as map_server does. A pixel's grey
value ``v`` is the mean of its colour channels (alpha left out) and its occupancy is
``p = (255 - v)/255`` (``v/255`` with ``negate``); ``p > occupied_thresh`` is occupied,
``p < free_thresh`` free. What lies between depends on the mode:

- ``trinary``: unknown;
- ``scale``: a graded occupancy (map_server writes ``99 (p - free_thresh)/(occupied_thresh - free_thresh)``),
  so not free, and not unknown either (``unknown_is_free`` leaves it blocked); in this mode a pixel that
  is not fully opaque (alpha < 255) is unknown whatever its grey value;
- ``raw``: the pixel value is the occupancy in percent, ``p = v/100`` (no negate), thresholded as above
  with the values between unknown; values above 100 are unknown.

A grid cell is free only if its pixel is free; unknown cells are blocked unless ``unknown_is_free``.

Frame: the world is in the map frame the YAML defines. As in map_server, the pixel at image row
``i`` (0 = top) and column ``j`` of an image ``H`` rows high has its centre at
``origin + R(yaw) ((j + 0.5) res, (H - 1 - i + 0.5) res)``: the image's lower-left corner sits at
``origin`` and the image is turned by ``yaw`` about it. A :class:`GridWorld` is axis-aligned, so for
a non-zero yaw it is the grid (same cell size) that covers the turned image:

- a yaw within ``QUARTER_TURN_TOLERANCE`` of a multiple of pi/2 is taken as exactly that multiple
  (logged) and the grid is turned cell for cell (``np.rot90``);
- any other yaw is resampled conservatively: an output cell is free only if everything it covers is a
  free pixel of the turned image (unknown pixels count as the loader counts them, i.e. free only with
  ``unknown_is_free``); cells reaching outside the turned image are blocked.
"""

from __future__ import annotations

import logging
import math
import os
import re
import warnings
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.world import GridWorld, check_coordinates, check_resolution

log = logging.getLogger(__name__)

MODES = ("trinary", "scale", "raw")
QUARTER_TURN_TOLERANCE = 0.01
"""A yaw within this many radians of a multiple of pi/2 is taken as exactly that multiple."""
_QUARTERS = {0: "0", 1: "pi/2", -1: "-pi/2", 2: "pi", -2: "-pi"}
_CHUNK = 1 << 18
"""Cells handled per batch when resampling for an arbitrary yaw (bounds the memory used)."""


def _number(cfg: dict, key: str, path: Path, default=None) -> float:
    if key not in cfg:
        if default is None:
            raise InputError(f"{path}: missing key '{key}' (a ROS map_server YAML needs it)")
        return default
    try:
        return float(cfg[key])
    except (TypeError, ValueError):
        raise InputError(f"{path}: '{key}' is {cfg[key]!r}, expected a number") from None


def read_ros_image(image_path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Grey values ``[rows, cols]`` (row 0 = top; the mean of the colour channels) and alpha (or None).

    Bilevel and palette images are converted to grey/RGBA first. Images above PIL's
    ``Image.MAX_IMAGE_PIXELS`` are refused (InputError), as are unreadable ones.
    """
    try:
        with warnings.catch_warnings():
            # PIL warns above Image.MAX_IMAGE_PIXELS and raises above twice that: refuse both
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with open(image_path, "rb") as fh, Image.open(fh) as im:
                if im.mode == "1":
                    im = im.convert("L")
                elif im.mode in ("P", "PA"):
                    im = im.convert("RGBA")
                im.load()
                arr = np.asarray(im)
    except FileNotFoundError:
        raise InputError(f"{image_path}: map image not found") from None
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as exc:
        found = re.search(r"\((\d+) pixels\)", str(exc))
        size = f"{int(found.group(1)):,} pixels" if found else str(exc)
        raise InputError(f"{image_path}: image too large ({size}; the limit is {Image.MAX_IMAGE_PIXELS:,} pixels)") from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise InputError(f"{image_path}: not a readable PGM/PNG image ({exc})") from None
    alpha = None
    if arr.ndim == 3:
        if arr.shape[2] in (2, 4):  # LA, RGBA: the last channel is alpha
            alpha = arr[..., -1].astype(float)
        colour = arr[..., :3] if arr.shape[2] >= 3 else arr[..., :1]
        arr = colour.astype(float).mean(axis=2)
    return arr.astype(float), alpha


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
    resolution = check_resolution(_number(cfg, "resolution", path), f"{path}: resolution")
    origin = cfg.get("origin")
    if not isinstance(origin, (list, tuple)) or len(origin) < 2:
        raise InputError(f"{path}: 'origin' is {origin!r}, expected [x, y, yaw]")
    try:
        origin = [float(v) for v in origin]
    except (TypeError, ValueError):
        raise InputError(f"{path}: 'origin' is {cfg['origin']!r}, expected numbers [x, y, yaw]") from None
    xy = check_coordinates(origin[:2], f"{path}: origin")
    yaw = origin[2] if len(origin) > 2 else 0.0
    if not math.isfinite(yaw):
        raise InputError(f"{path}: origin yaw {yaw}: expected a finite angle in radians")
    negate = _number(cfg, "negate", path, default=0.0)
    if not math.isfinite(negate):
        raise InputError(f"{path}: negate {negate}: expected 0 or 1")
    occ_t = _number(cfg, "occupied_thresh", path, default=0.65)
    free_t = _number(cfg, "free_thresh", path, default=0.196)
    if not (0 <= free_t <= occ_t <= 1):
        raise InputError(f"{path}: thresholds free_thresh={free_t}, occupied_thresh={occ_t}: expected 0 <= free <= occupied <= 1")
    mode = cfg.get("mode", "trinary")
    if mode not in MODES:
        raise InputError(f"{path}: mode {mode!r}, expected one of {', '.join(MODES)}")

    grey, alpha = read_ros_image(path.parent / cfg["image"])  # [rows, cols], row 0 = top
    if mode == "raw":
        p = grey / 100.0
        unknown = grey > 100
    else:
        p = grey / 255.0 if negate else (255.0 - grey) / 255.0
        unknown = np.zeros_like(p, dtype=bool)
        if mode == "scale" and alpha is not None:
            unknown = alpha < 255  # map_server: any transparency is unknown in scale mode
    occupied = (p > occ_t) & ~unknown  # raw values > 100 are unknown, not occupied
    free = (p < free_t) & ~unknown & ~occupied
    if mode != "scale":
        unknown = ~free & ~occupied  # trinary and raw: between the thresholds is unknown
    # scale: values between the thresholds are graded occupancy, neither free nor unknown
    blocked = ~free if not unknown_is_free else ~free & ~unknown
    grid = np.flipud(blocked).T  # -> [x, y] with y up, in the image's own (unturned) frame
    grid, lo, resampled = _turn(grid, resolution, xy, yaw, path)
    meta = {"format": "ros", "mode": mode}
    if yaw != 0.0:
        meta.update(origin_yaw=yaw, yaw_resampled=resampled)
    return GridWorld(
        occupied=grid,
        resolution=resolution,
        origin=lo,
        name=name or path.stem,
        source=str(path),
        meta=meta,
    )


def _turn(grid: np.ndarray, res: float, origin: np.ndarray, yaw: float, path: Path):
    """The axis-aligned grid of ``grid`` (``[W, H]``, lower-left corner at ``origin``) turned by ``yaw`` about
    ``origin``: ``(grid, lower corner, resampled?)``. See the module docstring for the rules."""
    if yaw == 0.0:
        return grid, origin, False
    k_turns = round(yaw / (0.5 * math.pi))
    off = yaw - k_turns * 0.5 * math.pi
    if abs(off) > QUARTER_TURN_TOLERANCE:
        out, lo = _resample(grid, res, origin, yaw)
        log.info("%s: origin yaw %.6g rad resampled conservatively to an axis-aligned grid %s", path, yaw, out.shape)
        return out, lo, True
    k = k_turns % 4
    rot = np.round([[math.cos(k * 0.5 * math.pi), -math.sin(k * 0.5 * math.pi)],
                    [math.sin(k * 0.5 * math.pi), math.cos(k * 0.5 * math.pi)]])
    corners = np.array([[0, 0], [grid.shape[0], 0], [0, grid.shape[1]], list(grid.shape)], float) * res
    lo = origin + (corners @ rot.T).min(axis=0)
    if abs(off) > 1e-12:
        # how far the farthest corner is from where the YAML's exact yaw puts it
        shift = abs(off) * float(np.linalg.norm(corners, axis=1).max())
        level = logging.WARNING if shift > 0.5 * res else logging.INFO
        log.log(level, "%s: origin yaw %.6g rad taken as exactly %s (moves the far corner by %.3g m)",
                path, yaw, _QUARTERS.get(k_turns, f"{k_turns}*pi/2"), shift)
    return np.rot90(grid, k), lo, False


def _resample(grid: np.ndarray, res: float, origin: np.ndarray, yaw: float):
    """Conservative axis-aligned resampling of ``grid`` turned by ``yaw``: ``(blocked [nx, ny], lower corner)``.

    An output cell is blocked if a corner of it lies outside the turned image (the image is convex, so
    four corners inside means all of it is inside) or if it overlaps a blocked source cell by more than
    a boundary; overlap of two squares is tested exactly on their four edge directions (separating axes).
    """
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    size = np.array(grid.shape, float) * res
    corners = np.array([[0, 0], [size[0], 0], [0, size[1]], size]) @ rot.T
    lo = origin + corners.min(axis=0)
    n = np.maximum(np.ceil((corners.max(axis=0) - corners.min(axis=0)) / res - 1e-9).astype(np.int64), 1)
    eps = 1e-9 * res

    # 1. output cells that lie wholly inside the turned image: all four corners inside
    corner_in = np.zeros((n[0] + 1, n[1] + 1), dtype=bool)
    ys = lo[1] - origin[1] + np.arange(n[1] + 1) * res
    rows = max(1, _CHUNK // (n[1] + 1))
    for a0 in range(0, n[0] + 1, rows):
        xs = (lo[0] - origin[0] + np.arange(a0, min(a0 + rows, n[0] + 1)) * res)[:, None]
        qx, qy = c * xs + s * ys, -s * xs + c * ys  # image-frame coordinates of the corners
        corner_in[a0 : a0 + rows] = ((qx >= -eps) & (qx <= size[0] + eps) & (qy >= -eps) & (qy <= size[1] + eps))
    out = ~(corner_in[:-1, :-1] & corner_in[1:, :-1] & corner_in[:-1, 1:] & corner_in[1:, 1:])

    # 2. output cells overlapping a blocked source cell; a turned cell's bounding box spans at most 3 cells per axis
    reach = 0.5 * res * (1.0 + abs(c) + abs(s))  # centre distance below which the squares overlap, per axis
    offsets = np.stack(np.meshgrid(np.arange(3), np.arange(3), indexing="ij"), axis=-1).reshape(-1, 2)
    blocked = np.argwhere(grid)
    for b0 in range(0, len(blocked), max(1, _CHUNK // 9)):
        src = blocked[b0 : b0 + _CHUNK // 9]
        q = (src + 0.5) * res  # source cell centres, image frame
        centre = q @ rot.T + origin - lo  # ... in the output frame
        first = np.floor((centre - 0.5 * res * (abs(c) + abs(s))) / res).astype(np.int64)
        cand = first[:, None, :] + offsets[None]  # [B, 9, 2] output cells near each source cell
        cc = (cand + 0.5) * res - centre[:, None, :]  # output centre minus source centre, output frame
        local = cc @ rot  # ... in the image frame (rot^T applied to each row vector)
        hit = (np.all(np.abs(cc) < reach - eps, axis=2) & np.all(np.abs(local) < reach - eps, axis=2)
               & np.all((cand >= 0) & (cand < n), axis=2))
        out[tuple(cand[hit].T)] = True
    return out, lo


def save_ros_map(world: GridWorld, yaml_path: str | os.PathLike) -> None:
    """Write a 2D world as map_server YAML + PGM (occupied 0, free 254), atomically."""
    from fbnt_ompl.core.io import atomic_write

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
