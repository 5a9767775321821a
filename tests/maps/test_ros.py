"""ROS map_server maps: the shipped small house, and the YAML/PGM rules on tiny synthetic maps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from fbnt_ompl.errors import InputError
from fbnt_ompl.maps.registry import MAPS_DIR, load_map
from fbnt_ompl.maps.ros import load_ros_map, save_ros_map
from fbnt_ompl.world import GridWorld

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


def test_scale_equals_trinary_occupancy(tmp_path):
    """Scale mode differs from trinary only in the values between the thresholds; blocking is the same."""
    tri = load_ros_map(write_map(tmp_path, name="t", mode="trinary"))
    scale = load_ros_map(write_map(tmp_path, name="s", mode="scale"))
    np.testing.assert_array_equal(scale.occupied, tri.occupied)
    assert scale.meta["mode"] == "scale"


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
    (dict(origin="[0.0, 0.0, 0.5]"), "yaw"),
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
