"""ROS map_server maps: the shipped small house, and the YAML/PGM rules on tiny synthetic maps."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.maps.registry import MAPS_DIR, load_map
from fbnt_ompl.core.maps.ros import load_ros_map, save_ros_map
from fbnt_ompl.core.world import GridWorld

# 2 rows x 4 columns of grey values; row 0 is the top of the image (max y)
GREY = np.array([[0, 254, 205, 100],
                 [254, 254, 254, 30]], dtype=np.uint8)


def write_map(tmp_path, grey=GREY, name="m", image=None, **cfg) -> Path:
    """A PGM of ``grey`` and a YAML beside it; ``cfg`` overrides/adds keys (value None drops a key)."""
    pgm = tmp_path / f"{name}.pgm"
    Image.fromarray(np.asarray(grey, np.uint8), mode="L").save(pgm)
    keys = {"image": image or pgm.name, "resolution": 0.5, "origin": "[-1.0, 2.0, 0.0]", "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196}
    keys.update(cfg)
    text = "".join(f"{k}: {v}\n" for k, v in keys.items() if v is not None)
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return path


def blocked_image(world: GridWorld) -> np.ndarray:
    """The world's occupancy back in image layout ``[rows, cols]`` (row 0 = top)."""
    return np.flipud(world.occupied.T)


def test_small_house():
    w = load_map("small_house")
    assert w.name == "small_house"
    assert w.resolution == pytest.approx(0.05)
    np.testing.assert_allclose(w.origin, [-12.5, -12.5])
    assert w.occupied.shape == (500, 500)
    np.testing.assert_allclose(w.hi, [12.5, 12.5])
    assert w.free_area == pytest.approx(157.6, abs=0.1)
    assert w.meta["format"] == "ros" and w.meta["mode"] == "trinary"
    assert "Apache" in w.meta["shipped_source"]
    # the same file loaded by path gives the same grid
    direct = load_ros_map(MAPS_DIR / "real" / "small_house.yaml")
    assert direct.fingerprint() == w.fingerprint()


def test_small_house_unknown_is_free():
    """Most of the small house image is unknown (grey 205): it is blocked unless asked otherwise."""
    known = load_map("small_house")
    loose = load_map("small_house", unknown_is_free=True)
    assert loose.free_area > 3 * known.free_area
    assert np.all(loose.occupied <= known.occupied)  # only unknown cells change


def test_trinary_layout_and_frame(tmp_path):
    w = load_ros_map(write_map(tmp_path))
    assert w.resolution == 0.5
    np.testing.assert_allclose(w.origin, [-1.0, 2.0])
    assert w.occupied.shape == (4, 2)  # [x = columns, y = rows]
    # 0 occupied, 254 free, 205 unknown (p = 0.196 is not < free_thresh), 100 between -> unknown, 30 occupied
    np.testing.assert_array_equal(blocked_image(w), [[True, False, True, True], [False, False, False, True]])
    # image row 0 is the top: the black pixel (row 0, col 0) is cell x=0, y=1
    assert w.occupied[0, 1] and not w.occupied[0, 0]
    assert w.is_occupied_cell(np.array([[-0.75, 2.75]]))[0]
    assert not w.is_occupied_cell(np.array([[-0.75, 2.25]]))[0]
    assert w.free_area == pytest.approx(4 * 0.25)


def test_unknown_is_free_flips_only_unknown(tmp_path):
    w = load_ros_map(write_map(tmp_path), unknown_is_free=True)
    np.testing.assert_array_equal(blocked_image(w), [[True, False, False, False], [False, False, False, True]])


def test_negate(tmp_path):
    # with negate, p = v / 255: 0 is free, 254 occupied, 205 (p = 0.80) occupied, 100 (0.39) unknown, 30 (0.12) free
    w = load_ros_map(write_map(tmp_path, negate=1))
    np.testing.assert_array_equal(blocked_image(w), [[False, True, True, True], [True, True, True, False]])


def test_scale_mode_hand_computed(tmp_path):
    """map_server's scale rule: p = (255 - v)/255; p > occupied_thresh occupied (100), p < free_thresh free (0),
    between a graded occupancy 99 (p - free)/(occ - free): blocked, and not unknown, so --unknown-free keeps it."""
    grey = np.array([[0, 60, 130, 200, 255]], np.uint8)  # p = 1.0, 0.765, 0.490, 0.216, 0.0
    scale = load_ros_map(write_map(tmp_path, grey=grey, name="s", mode="scale"))
    assert scale.meta["mode"] == "scale"
    np.testing.assert_array_equal(blocked_image(scale), [[True, True, True, True, False]])
    loose = load_ros_map(write_map(tmp_path, grey=grey, name="s2", mode="scale"), unknown_is_free=True)
    np.testing.assert_array_equal(blocked_image(loose), [[True, True, True, True, False]])
    # trinary: the two values between the thresholds are unknown, so --unknown-free frees them
    tri = load_ros_map(write_map(tmp_path, grey=grey, name="t", mode="trinary"), unknown_is_free=True)
    np.testing.assert_array_equal(blocked_image(tri), [[True, True, False, False, False]])


def test_scale_mode_alpha_is_unknown(tmp_path):
    """In scale mode any transparency is unknown (map_server); trinary ignores alpha."""
    rgba = np.array([[[255, 255, 255, 255], [255, 255, 255, 0], [0, 0, 0, 128], [130, 130, 130, 255]]], np.uint8)
    Image.fromarray(rgba, mode="RGBA").save(tmp_path / "a.png")
    scale = load_ros_map(write_map(tmp_path, name="a", image="a.png", mode="scale"))
    np.testing.assert_array_equal(blocked_image(scale), [[False, True, True, True]])
    loose = load_ros_map(write_map(tmp_path, name="a2", image="a.png", mode="scale"), unknown_is_free=True)
    np.testing.assert_array_equal(blocked_image(loose), [[False, False, False, True]])
    tri = load_ros_map(write_map(tmp_path, name="a3", image="a.png", mode="trinary"), unknown_is_free=True)
    np.testing.assert_array_equal(blocked_image(tri), [[False, False, True, False]])


def test_palette_and_bilevel_images(tmp_path):
    """Palette PNGs are read by colour, not by palette index; bilevel images as 0/255."""
    pal = Image.fromarray(np.array([[0, 1, 1], [1, 0, 1]], np.uint8), mode="P")
    pal.putpalette([255, 255, 255, 0, 0, 0])  # index 0 white (free), 1 black (occupied)
    pal.save(tmp_path / "p.png")
    w = load_ros_map(write_map(tmp_path, name="p", image="p.png"))
    np.testing.assert_array_equal(blocked_image(w), [[False, True, True], [True, False, True]])
    Image.fromarray(np.array([[255, 0, 0], [0, 255, 0]], np.uint8), mode="L").convert("1").save(tmp_path / "b.png")
    w = load_ros_map(write_map(tmp_path, name="b", image="b.png"))
    np.testing.assert_array_equal(blocked_image(w), [[False, True, True], [True, False, True]])


def test_raw_mode(tmp_path):
    # raw: the value is the occupancy in percent; > 100 is unknown
    grey = np.array([[0, 10, 50, 100], [101, 255, 19, 66]], np.uint8)
    w = load_ros_map(write_map(tmp_path, grey=grey, mode="raw"))
    # p: 0 free, 0.10 free, 0.50 unknown, 1.0 occupied / 1.01 unknown, 2.55 unknown, 0.19 free, 0.66 occupied
    np.testing.assert_array_equal(blocked_image(w), [[False, False, True, True], [True, True, False, True]])
    loose = load_ros_map(write_map(tmp_path, grey=grey, mode="raw", name="r2"), unknown_is_free=True)
    np.testing.assert_array_equal(blocked_image(loose), [[False, False, False, True], [False, False, False, True]])


def test_thresholds(tmp_path):
    grey = np.array([[150, 100, 50]], np.uint8)  # p = 0.41, 0.61, 0.80
    default = load_ros_map(write_map(tmp_path, grey=grey, name="d"))
    np.testing.assert_array_equal(blocked_image(default), [[True, True, True]])  # unknown, unknown, occupied
    loose = load_ros_map(write_map(tmp_path, grey=grey, name="l"), unknown_is_free=True)
    np.testing.assert_array_equal(blocked_image(loose), [[False, False, True]])
    # a higher free threshold frees the lighter pixel; a higher occupied threshold un-occupies the darkest
    w = load_ros_map(write_map(tmp_path, grey=grey, name="f", free_thresh=0.5, occupied_thresh=0.9), unknown_is_free=True)
    np.testing.assert_array_equal(blocked_image(w), [[False, False, False]])
    w = load_ros_map(write_map(tmp_path, grey=grey, name="g", free_thresh=0.5, occupied_thresh=0.9))
    np.testing.assert_array_equal(blocked_image(w), [[False, True, True]])
    w = load_ros_map(write_map(tmp_path, grey=grey, name="o", occupied_thresh=0.3), unknown_is_free=True)
    np.testing.assert_array_equal(blocked_image(w), [[True, True, True]])


def test_png_and_rgb_image(tmp_path):
    rgb = np.stack([GREY] * 3, axis=-1)
    Image.fromarray(rgb, mode="RGB").save(tmp_path / "c.png")
    w = load_ros_map(write_map(tmp_path, name="c", image="c.png"))
    ref = load_ros_map(write_map(tmp_path, name="ref"))
    np.testing.assert_array_equal(w.occupied, ref.occupied)


def test_save_round_trip(tmp_path):
    occ = np.zeros((6, 4), bool)
    occ[1, 2] = occ[5, 0] = True
    w = GridWorld(occ, 0.25, np.array([1.5, -2.0]))
    save_ros_map(w, tmp_path / "out.yaml")
    back = load_ros_map(tmp_path / "out.yaml")
    np.testing.assert_array_equal(back.occupied, occ)
    assert back.fingerprint() == w.fingerprint()


@pytest.mark.parametrize("cfg, match", [
    (dict(resolution=None), "resolution"),
    (dict(origin=None), "origin"),
    (dict(image=None), "image"),
    (dict(resolution="abc"), "resolution"),
    (dict(resolution=-0.1), "resolution"),
    (dict(origin="[0.0]"), "origin"),
    (dict(origin="[a, b, 0]"), "origin"),
    (dict(mode="fancy"), "mode"),
    (dict(free_thresh=0.9, occupied_thresh=0.5), "thresh"),
])
def test_bad_yaml_values(tmp_path, cfg, match):
    path = write_map(tmp_path, **cfg)
    if cfg.get("image", "") is None:  # write_map puts the default back when image is None: drop the key by hand
        path.write_text("\n".join(ln for ln in path.read_text().splitlines() if not ln.startswith("image:")) + "\n")
    with pytest.raises(InputError, match=match) as exc:
        load_ros_map(path)
    assert path.name in str(exc.value)


def test_malformed_yaml(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("image: m.pgm\nresolution: [0.05\norigin: {\n")
    with pytest.raises(InputError, match="malformed YAML") as exc:
        load_ros_map(path)
    assert "broken.yaml" in str(exc.value)


def test_yaml_not_a_mapping(tmp_path):
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(InputError, match="list.yaml"):
        load_ros_map(path)


def test_missing_yaml(tmp_path):
    with pytest.raises(InputError, match="nothere.yaml"):
        load_ros_map(tmp_path / "nothere.yaml")
    with pytest.raises(InputError, match="nothere.yaml"):
        load_map(tmp_path / "nothere.yaml")


def test_missing_image(tmp_path):
    path = write_map(tmp_path, image="ghost.pgm")
    with pytest.raises(InputError, match="ghost.pgm") as exc:
        load_ros_map(path)
    assert "not found" in str(exc.value)


@pytest.mark.parametrize("content", [b"this is not an image\n", b"P5\n10 10\n255\nabc"])
def test_not_an_image(tmp_path, content):
    (tmp_path / "junk.pgm").write_bytes(content)
    path = write_map(tmp_path, name="j", image="junk.pgm")
    with pytest.raises(InputError, match="junk.pgm"):
        load_ros_map(path)


def test_unknown_map_format(tmp_path):
    path = tmp_path / "map.txt"
    path.write_text("hello")
    with pytest.raises(InputError, match="map.txt"):
        load_map(path)


# --- non-finite, out-of-range and oversized inputs -------------------------------------------------------

@pytest.mark.parametrize("cfg, match", [
    (dict(resolution=".inf"), "resolution inf"),
    (dict(resolution="-.inf"), "resolution -inf"),
    (dict(resolution=".nan"), "resolution nan"),
    (dict(resolution="1e300"), "resolution 1e.300"),
    (dict(resolution="1e-9"), "resolution 1e-09"),
    (dict(resolution=0), "resolution 0"),
    (dict(origin="[.nan, 0.0, 0.0]"), "origin .nan"),
    (dict(origin="[0.0, .inf, 0.0]"), "origin .0.0, inf"),
    (dict(origin="[1e308, 0.0, 0.0]"), "origin .1e.308"),
    (dict(origin="[0.0, -2e6, 0.0]"), "origin"),
    (dict(origin="[999999.5, 0.0, 0.0]"), "reaches"),  # the origin is in range, the far side (+2 m) is not
    (dict(origin="[0.0, 0.0, .nan]"), "yaw nan"),
    (dict(origin="[0.0, 0.0, .inf]"), "yaw inf"),
    (dict(negate=".nan"), "negate nan"),
])
def test_non_finite_and_out_of_range_yaml(tmp_path, cfg, match):
    path = write_map(tmp_path, name="bad", **cfg)
    with pytest.raises(InputError, match=match) as exc:
        load_ros_map(path)
    assert "bad.yaml" in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize("limit", [5, 3])  # 8 pixels: above the limit (PIL warns), above twice it (PIL raises)
def test_decompression_bomb(tmp_path, monkeypatch, limit):
    path = write_map(tmp_path, name="big")  # GREY: 2 x 4 = 8 pixels
    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", limit)
    with pytest.raises(InputError, match="too large") as exc:
        load_ros_map(path)
    assert "big.pgm" in str(exc.value) and "8 pixels" in str(exc.value)


# --- origin yaw: map_server's frame ------------------------------------------------------------------------

RES = 0.5
OX, OY = 1.0, -2.0


def yaw_map(tmp_path, grey, yaw, name="y", **cfg) -> Path:
    return write_map(tmp_path, grey=grey, name=name, resolution=RES, origin=f"[{OX}, {OY}, {yaw!r}]", **cfg)


def map_server_point(i, j, h, yaw) -> np.ndarray:
    """Where map_server puts the centre of image pixel (row i from the top, column j): origin + R(yaw) q."""
    c, s = np.cos(yaw), np.sin(yaw)
    q = np.array([(j + 0.5) * RES, (h - 1 - i + 0.5) * RES])
    return np.array([OX, OY]) + np.array([[c, -s], [s, c]]) @ q


def random_grey(seed, shape=(7, 9)) -> np.ndarray:
    """Occupied (0), free (254) and unknown (205) pixels."""
    return np.random.default_rng(seed).choice(np.array([0, 254, 254, 205], np.uint8), size=shape)


@pytest.mark.parametrize("yaw, k, origin", [
    (np.pi / 2, 1, (OX - 7 * RES, OY)),  # image H = 7 rows, W = 9 columns
    (np.pi, 2, (OX - 9 * RES, OY - 7 * RES)),
    (-np.pi / 2, 3, (OX, OY - 9 * RES)),
])
@pytest.mark.parametrize("unknown_is_free", [False, True])
def test_quarter_turn_yaw_is_the_rotated_image(tmp_path, yaw, k, origin, unknown_is_free):
    grey = random_grey(1)
    turned = load_ros_map(yaw_map(tmp_path, grey, yaw), unknown_is_free=unknown_is_free)
    ref_path = write_map(tmp_path, grey=np.rot90(grey, k), name="ref", resolution=RES,
                         origin=f"[{origin[0]}, {origin[1]}, 0.0]")
    ref = load_ros_map(ref_path, unknown_is_free=unknown_is_free)
    np.testing.assert_allclose(turned.origin, origin, atol=1e-12)
    np.testing.assert_array_equal(turned.occupied, ref.occupied)
    assert turned.meta["origin_yaw"] == pytest.approx(yaw) and not turned.meta["yaw_resampled"]


def test_yaw_3_14_is_taken_as_pi(tmp_path, caplog):
    """The MIT Stata basement map has yaw 3.14: accepted as pi, with a one-line note."""
    grey = random_grey(2)
    exact = load_ros_map(yaw_map(tmp_path, grey, np.pi, name="pi"))
    with caplog.at_level(logging.INFO, logger="fbnt_ompl.core.maps.ros"):
        near = load_ros_map(yaw_map(tmp_path, grey, 3.14, name="stata"))
    np.testing.assert_array_equal(near.occupied, exact.occupied)
    np.testing.assert_allclose(near.origin, exact.origin)
    notes = [r.getMessage() for r in caplog.records if "taken as exactly pi" in r.getMessage()]
    assert len(notes) == 1 and "stata.yaml" in notes[0] and "3.14" in notes[0] and "\n" not in notes[0]


@pytest.mark.parametrize("yaw", [0.0, np.pi / 2, np.pi, -np.pi / 2, 0.3, 2.0, -2.5])
def test_marked_pixel_lands_where_map_server_puts_it(tmp_path, yaw):
    h, wd = 9, 11
    grey = np.full((h, wd), 254, np.uint8)
    i, j = 2, 7
    grey[i, j] = 0
    w = load_ros_map(yaw_map(tmp_path, grey, yaw))
    p = map_server_point(i, j, h, yaw)
    assert w.is_occupied_cell(p[None])[0]
    centres = w.cell_centres().reshape(-1, 2)
    blocked = w.occupied.reshape(-1)
    if not w.meta.get("yaw_resampled"):
        # a turned grid is exact: the one blocked cell is the pixel's
        assert blocked.sum() == 1 and np.linalg.norm(centres[blocked][0] - p) < 1e-9
    else:
        # resampled: away from the border, the blocked cells are those overlapping the pixel's square
        c, s = np.cos(yaw), np.sin(yaw)
        q = (centres - [OX, OY]) @ np.array([[c, -s], [s, c]])  # image-frame coordinates of the centres
        inner = np.all((q > 1.5 * RES) & (q < np.array([wd, h]) * RES - 1.5 * RES), axis=1)
        near = np.linalg.norm(centres - p, axis=1)
        assert (blocked & inner).sum() >= 1
        assert np.all(near[blocked & inner] < np.sqrt(2) * RES)


@pytest.mark.parametrize("yaw", [0.3, 2.0, -2.5])
@pytest.mark.parametrize("unknown_is_free", [False, True])
def test_arbitrary_yaw_is_conservative(tmp_path, yaw, unknown_is_free):
    """Every free output cell is free in the turned source at its (just inset) corners, centre and 16 random
    points; every point sampled in a non-free pixel is in a blocked cell; the free area is not lost wholesale."""
    h, wd = 14, 17
    grey = np.random.default_rng(3).choice(np.array([0, 205, 254], np.uint8), size=(h, wd), p=[0.04, 0.02, 0.94])
    grey[3:6, 4:9] = 0  # a block
    grey[9, 2:15] = 205  # an unknown line
    source_free = (grey == 254) | ((grey == 205) & unknown_is_free)
    w = load_ros_map(yaw_map(tmp_path, grey, yaw), unknown_is_free=unknown_is_free)
    assert w.meta["yaw_resampled"]

    def source_is_free(points):
        c, s = np.cos(yaw), np.sin(yaw)
        q = (points - [OX, OY]) @ np.array([[c, -s], [s, c]])
        col = np.floor(q[:, 0] / RES).astype(int)
        row = h - 1 - np.floor(q[:, 1] / RES).astype(int)
        inside = (col >= 0) & (col < wd) & (row >= 0) & (row < h)
        ok = np.zeros(len(points), bool)
        ok[inside] = source_free[row[inside], col[inside]]
        return ok

    rng = np.random.default_rng(0)
    free_idx = np.argwhere(~w.occupied)
    inset = 1e-6
    unit = np.array([[inset, inset], [1 - inset, inset], [inset, 1 - inset], [1 - inset, 1 - inset], [0.5, 0.5]])
    unit = np.concatenate([unit, rng.uniform(inset, 1 - inset, size=(16, 2))])
    pts = w.origin + (free_idx[:, None, :] + unit[None]) * RES  # [cells, 21, 2]
    assert source_is_free(pts.reshape(-1, 2)).all()
    # the same from the source side: the (just inset) corners and a 5 x 5 lattice of every non-free pixel
    # lie in blocked cells (a pixel corner poking into a cell is the overlap the cell's own points miss)
    lattice = np.stack(np.meshgrid(*[np.linspace(inset, 1 - inset, 5)] * 2, indexing="ij"), -1).reshape(-1, 2)
    c, s = np.cos(yaw), np.sin(yaw)
    for i, j in np.argwhere(~source_free):
        q = (np.array([j, h - 1 - i]) + lattice) * RES  # image-frame points of pixel (i, j)
        points = np.array([OX, OY]) + q @ np.array([[c, -s], [s, c]]).T
        assert w.is_occupied_cell(points).all(), (i, j)
        assert w.is_occupied_cell(map_server_point(i, j, h, yaw)[None])[0]
    # not trivially conservative: at least half of the source's free area survives
    assert len(free_idx) >= 0.5 * source_free.sum()


def _clip_area(poly: np.ndarray, square: np.ndarray) -> float:
    """Area of convex polygon ``poly`` [k, 2] inside convex ``square`` [4, 2] (counter-clockwise), by
    Sutherland-Hodgman clipping against each edge of ``square``: an oracle independent of the loader."""
    pts = list(poly)
    for a, b in zip(square, np.roll(square, -1, axis=0)):
        side = [(b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) for p in pts]
        out = []
        for k in range(len(pts)):
            p, q, sp, sq = pts[k], pts[(k + 1) % len(pts)], side[k], side[(k + 1) % len(pts)]
            if sp >= 0:
                out.append(p)
            if (sp >= 0) != (sq >= 0):
                out.append(p + sp / (sp - sq) * (q - p))
        pts = out
        if len(pts) < 3:
            return 0.0
    x, y = np.array(pts).T
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


@pytest.mark.parametrize("yaw", [0.3, 2.0])
def test_arbitrary_yaw_matches_exact_overlap(tmp_path, yaw):
    """A cell is blocked exactly when it is not wholly inside the turned image or it overlaps a non-free pixel
    by a positive area (neither more nor less blocking than that)."""
    h, wd = 8, 10
    grey = np.random.default_rng(5).choice(np.array([0, 205, 254], np.uint8), size=(h, wd), p=[0.1, 0.05, 0.85])
    w = load_ros_map(yaw_map(tmp_path, grey, yaw))
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    unit = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    image = np.array([OX, OY]) + (unit * [wd * RES, h * RES]) @ rot.T
    pixels = [np.array([OX, OY]) + ((np.array([j, h - 1 - i]) + unit) * RES) @ rot.T
              for i, j in np.argwhere(grey != 254)]
    expect = np.zeros_like(w.occupied)
    for a, b in np.ndindex(*w.occupied.shape):
        cell = w.origin + (np.array([a, b]) + unit) * RES
        outside = _clip_area(cell, image) < RES**2 * (1 - 1e-9)
        expect[a, b] = outside or any(_clip_area(cell, px) > 1e-9 * RES**2 for px in pixels)
    np.testing.assert_array_equal(w.occupied, expect)
    assert (~expect).sum() > 0.3 * (grey == 254).sum()  # the oracle itself leaves a fair free area
