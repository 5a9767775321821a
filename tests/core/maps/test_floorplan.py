"""Generated floor plans: determinism, area and room count, connectivity, doors, shipped files."""

from __future__ import annotations

import numpy as np
import pytest

from fbnt_ompl.core.maps.floorplan import (
    GIBSON_TABLE,
    FloorPlanConfig,
    generate_floorplan,
    generate_gibson_like,
    gibson_config,
    write_gibson_like,
)
from fbnt_ompl.core.maps.registry import MAPS_DIR, load_map


@pytest.fixture(scope="module")
def aloha():
    return generate_gibson_like("Aloha")


def test_seeded_determinism(aloha):
    again = generate_gibson_like("aloha")
    assert again.fingerprint() == aloha.fingerprint()
    other = generate_floorplan(gibson_config("Aloha", seed=7))
    assert other.fingerprint() != aloha.fingerprint()


@pytest.mark.parametrize("name", ["Aloha", "Foyil", "Calavo"])
def test_area_and_rooms(name):
    row = next(e for e in GIBSON_TABLE if e.name == name)
    w = generate_gibson_like(name)
    assert w.dim == 2 and w.resolution == 0.05
    assert w.meta["rooms"] == row.rooms
    assert w.meta["target_area"] == row.area and w.meta["seed"] == row.seed
    assert w.free_area == pytest.approx(row.area, rel=0.03)
    # one free component for a 0.2 m robot, covering most of the free area
    labels = w.components(0.2)
    assert labels.max() == 1
    assert w.meta["doors"] >= row.rooms - 1


def test_connected_and_bordered(aloha):
    occ = aloha.occupied
    assert occ[0, :].all() and occ[-1, :].all() and occ[:, 0].all() and occ[:, -1].all()
    free = aloha.free_for_robot(0.2)
    assert free.sum() * 0.05**2 > 0.5 * aloha.free_area


def test_door_widths(aloha):
    widths = np.array(aloha.meta["door_widths"])
    assert len(widths) >= 7
    assert np.all((widths >= 0.8 - 1e-9) & (widths <= 1.0 + 1e-9))
    cfg = FloorPlanConfig(target_area=60.0, rooms=4, door_width=(0.85, 0.9), clutter=0.0, seed=3)
    w = generate_floorplan(cfg)
    assert all(0.85 - 1e-9 <= d <= 0.9 + 1e-9 for d in w.meta["door_widths"])
    assert w.meta["rooms"] == 4 and w.components(0.2).max() == 1


def test_corridor_and_config_checks():
    w = generate_floorplan(FloorPlanConfig(target_area=150.0, rooms=10, corridor=True, seed=5))
    assert w.meta["rooms"] == 10 and w.meta["corridor"]
    assert w.free_area == pytest.approx(150.0, rel=0.03)
    assert w.components(0.2).max() == 1
    for bad in (dict(rooms=0), dict(target_area=-1.0), dict(door_width=(0.3, 0.35)), dict(clutter=0.9),
                dict(rooms=1, corridor=True)):
        with pytest.raises(ValueError):
            generate_floorplan(FloorPlanConfig(**{"target_area": 50.0, "rooms": 3, **bad}))
    with pytest.raises(ValueError, match="cannot fit"):
        generate_floorplan(FloorPlanConfig(target_area=20.0, rooms=12))
    with pytest.raises(ValueError, match="unknown Gibson"):
        generate_gibson_like("Nowhere")


def test_write_roundtrip(tmp_path, aloha, monkeypatch):
    import fbnt_ompl.core.maps.floorplan as fp

    monkeypatch.setattr(fp, "GIBSON_TABLE", GIBSON_TABLE[:1])
    (path,) = write_gibson_like(tmp_path)
    assert path.name == "aloha.yaml" and path.with_suffix(".pgm").exists()
    w = load_map(path)
    assert np.array_equal(w.occupied, aloha.occupied)


@pytest.mark.parametrize("row", GIBSON_TABLE, ids=[e.name for e in GIBSON_TABLE])
def test_shipped_maps(row):
    assert (MAPS_DIR / "generated" / f"{row.name.lower()}.yaml").exists()
    w = load_map(row.name.lower())
    assert w.dim == 2 and w.resolution == 0.05
    assert w.free_area == pytest.approx(row.area, rel=0.03)
    assert w.components(0.2).max() == 1


@pytest.mark.parametrize("name", ["Foyil", "Kerrtown"])
def test_shipped_maps_are_generator_output(name):
    """The shipped file is exactly what the generator makes (so its room count is the table's)."""
    assert np.array_equal(load_map(name.lower()).occupied, generate_gibson_like(name).occupied)
