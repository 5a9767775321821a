"""Moving AI grids and scenarios: the shipped room-32-32-4 map, its .scen file, and tiny synthetic files."""

from __future__ import annotations

import numpy as np
import pytest

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.maps.movingai import load_movingai_map, load_scenarios
from fbnt_ompl.core.maps.registry import MAPS_DIR, load_map

TINY = """type octile
height 3
width 4
map
@.T.
..GS
.O.W
"""


def test_room32_dims_and_cells(room32):
    assert room32.occupied.shape == (32, 32)
    assert room32.resolution == 1.0
    np.testing.assert_allclose(room32.lo, [0, 0])
    np.testing.assert_allclose(room32.hi, [32, 32])
    # map row 0 (the top, y in [31, 32]) reads "@@@.@.@@@..."; row 1 reads "@...@..."
    assert room32.occupied[0, 31] and room32.occupied[1, 31] and not room32.occupied[3, 31]
    assert not room32.occupied[1, 30] and room32.occupied[4, 30]
    assert room32.is_occupied_cell(np.array([[0.5, 31.5]]))[0]
    assert not room32.is_occupied_cell(np.array([[3.5, 31.5]]))[0]
    lines = (MAPS_DIR / "movingai" / "room-32-32-4.map").read_text().splitlines()[4:]
    n_free = sum(c in ".GS" for ln in lines for c in ln[:32])
    assert room32.free_area == pytest.approx(n_free)


def test_cell_size_scales(tmp_path):
    path = tmp_path / "tiny.map"
    path.write_text(TINY)
    w = load_movingai_map(path, cell_size=0.5)
    assert w.resolution == 0.5 and w.occupied.shape == (4, 3)
    np.testing.assert_allclose(w.hi, [2.0, 1.5])
    # rows top-down -> y = 2, 1, 0; '.', 'G', 'S' passable, '@', 'T', 'O', 'W' blocked
    expect_rows = [[1, 0, 1, 0], [0, 0, 0, 0], [0, 1, 0, 1]]
    np.testing.assert_array_equal(np.flipud(w.occupied.T), np.array(expect_rows, bool))
    assert w.meta["grid_height"] == 3
    assert load_map(path, cell_size=2.0).resolution == 2.0


@pytest.mark.parametrize("text, match", [
    ("type octile\nwidth 4\nmap\n....\n", "not a Moving AI map"),
    ("type octile\nheight 3\nwidth 4\nmap\n....\n....\n", "expected 3 rows"),
    ("type octile\nheight 2\nwidth 4\nmap\n....\n..\n", "expected 2 rows"),
    ("type octile\nheight x\nwidth 4\nmap\n....\n", "not a Moving AI map"),
])
def test_bad_map(tmp_path, text, match):
    path = tmp_path / "bad.map"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as exc:
        load_movingai_map(path)
    assert "bad.map" in str(exc.value)


@pytest.mark.parametrize("text, match", [
    ("", "not a Moving AI map"),
    ("type octile\nheight 0\nwidth 0\nmap\n", "empty Moving AI map .height 0, width 0"),
    ("type octile\nheight 3\nwidth 0\nmap\n\n\n\n", "empty Moving AI map .height 3, width 0"),
    ("type octile\nheight -2\nwidth 4\nmap\n....\n", "empty Moving AI map"),
])
def test_empty_map(tmp_path, text, match):
    path = tmp_path / "empty.map"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as exc:
        load_map(path)
    assert "empty.map" in str(exc.value)


def test_missing_map(tmp_path):
    with pytest.raises(InputError, match="gone.map"):
        load_movingai_map(tmp_path / "gone.map")


@pytest.mark.parametrize("cell_size", [0.0, -1.0, float("nan"), float("inf"), float("-inf"), 1e300, 1e-9])
def test_bad_cell_size(tmp_path, cell_size):
    """Refused by the loader and by load_map (which used to turn 0 into 1 m), for files and shipped maps."""
    (tmp_path / "t.map").write_text(TINY)
    for load in (lambda: load_movingai_map(tmp_path / "t.map", cell_size=cell_size),
                 lambda: load_map(tmp_path / "t.map", cell_size=cell_size),
                 lambda: load_map("room-32-32-4", cell_size=cell_size)):
        with pytest.raises(InputError, match="cell size") as exc:
            load()
        assert repr(cell_size) in str(exc.value)


def test_extent_beyond_bound(tmp_path):
    """Each value in range (1000 m cells), but the map would reach 1,001,000 m."""
    path = tmp_path / "wide.map"
    path.write_text("type octile\nheight 1\nwidth 1001\nmap\n" + "." * 1001 + "\n")
    with pytest.raises(InputError, match="reaches") as exc:
        load_map(path, cell_size=1000.0)
    assert "wide.map" in str(exc.value)
    assert load_map(path, cell_size=999.0).hi[0] == pytest.approx(999.0 * 1001)


def test_room32_scenarios(room32, scen32):
    sc = load_scenarios(scen32, room32)
    assert len(sc) == 341
    # first line: "5 room-32-32-4.map 32 32 21 14 9 0 23.65685425"
    first = sc[0]
    assert first.bucket == 5
    np.testing.assert_allclose(first.start, [21.5, 32 - 14 - 0.5])
    np.testing.assert_allclose(first.goal, [9.5, 32 - 0 - 0.5])
    assert first.optimal_length == pytest.approx(23.65685425)
    # every scenario's start and goal are on passable cells and inside the map
    pts = np.array([p for s in sc for p in (s.start, s.goal)])
    assert np.all(room32.in_bounds(pts))
    assert not room32.is_occupied_cell(pts).any()
    assert all(s.optimal_length >= np.linalg.norm(s.goal - s.start) - 1e-6 for s in sc)


def test_scenarios_scale_with_cell_size(tmp_path, scen32):
    w = load_movingai_map(MAPS_DIR / "movingai" / "room-32-32-4.map", cell_size=2.0)
    first = load_scenarios(scen32, w)[0]
    np.testing.assert_allclose(first.start, [(21 + 0.5) * 2, (32 - 14 - 0.5) * 2])
    np.testing.assert_allclose(first.goal, [(9 + 0.5) * 2, (32 - 0 - 0.5) * 2])
    assert first.optimal_length == pytest.approx(2 * 23.65685425)


@pytest.mark.parametrize("line, match", [
    ("1\troom.map\t32\t32\t1\t2\t3\n", "9 columns"),
    ("1\troom.map\t32\t32\ta\t2\t3\t4\t5.0\n", "non-numeric"),
])
def test_bad_scenarios(tmp_path, room32, line, match):
    path = tmp_path / "bad.scen"
    path.write_text("version 1\n" + line)
    with pytest.raises(InputError, match=match) as exc:
        load_scenarios(path, room32)
    assert "bad.scen:2" in str(exc.value)


def test_missing_scenarios(tmp_path, room32):
    with pytest.raises(InputError, match="none.scen"):
        load_scenarios(tmp_path / "none.scen", room32)
