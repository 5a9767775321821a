"""Figure files: the format follows the suffix, and one the backend cannot write is refused before any work."""

import shutil

import pytest

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.plot import check_figure_path, figure_formats, plot_world, plt, save_figure


def test_the_formats_include_what_the_commands_write():
    formats = figure_formats()
    assert {"png", "pdf", "svg"} <= set(formats)  # bench and diagnose write .png; users ask for these too
    assert "xyz" not in formats


@pytest.mark.parametrize("name", ["map.png", "map.PDF", "map.svg", "map"])
def test_a_writable_format_passes_and_is_written_in_that_format(name, box_world, tmp_path):
    path = check_figure_path(tmp_path / name, "-o")
    plot_world(box_world(), path)
    head = path.read_bytes()[:8]
    expected = {"png": b"\x89PNG", "pdf": b"%PDF", "svg": b"<?xml", "": b"\x89PNG"}[path.suffix.lstrip(".").lower()]
    assert head.startswith(expected), head


def test_an_unknown_format_is_one_line_naming_the_supported_ones(tmp_path):
    with pytest.raises(InputError) as err:
        check_figure_path(tmp_path / "map.xyz", "-o")
    msg = str(err.value)
    assert "\n" not in msg and "map.xyz" in msg and "'.xyz'" in msg and ".png" in msg and ".pdf" in msg
    assert not list(tmp_path.iterdir())  # nothing written


def test_save_figure_refuses_an_unknown_format_and_writes_nothing(tmp_path):
    fig, _ = plt.subplots()
    with pytest.raises(InputError, match="'.xyz'"):
        save_figure(fig, tmp_path / "f.xyz")
    assert not list(tmp_path.iterdir())


@pytest.mark.skipif(shutil.which("xelatex") is not None, reason="this machine has LaTeX: PGF can be written")
def test_a_format_whose_writer_is_missing_here_is_refused(tmp_path):
    with pytest.raises(InputError, match="cannot be written on this machine"):
        check_figure_path(tmp_path / "map.pgf", "-o")
    assert "pgf" not in figure_formats()


def _two_rooms_3d():
    """A 4 x 3 x 2 m voxel world at 0.1 m: floor, a wall across x = 2 m with a door, a table in the first room."""
    import numpy as np

    from fbnt_ompl.core.world import GridWorld

    occ = np.zeros((40, 30, 20), bool)
    occ[:, :, 0] = True  # the floor
    occ[19:21, :, :] = True
    occ[19:21, 12:18, 1:15] = False  # the door
    occ[5:12, 5:12, 6:8] = True  # a table top at 0.6-0.8 m
    return GridWorld(occupied=occ, resolution=0.1, origin=np.zeros(3), name="rooms3d")


def test_a_3d_world_draws_as_sections_with_its_paths(tmp_path):
    import numpy as np
    from matplotlib import image

    from fbnt_ompl.core.plot import SLICES, plot_world_3d, slice_heights

    world = _two_rooms_3d()
    zs = slice_heights(world)
    assert len(zs) == SLICES and np.all(np.diff(zs) > 0)
    assert world.lo[2] + 0.1 <= zs[0] and zs[-1] <= world.hi[2]  # within the free layers (the floor is solid)
    path = np.array([[1.0, 1.0, 0.3], [2.0, 1.5, 0.5], [3.0, 2.0, 1.2]])
    out = tmp_path / "rooms.png"
    plot_world(world, out, paths=[path], labels=["p"], starts=path[:1], goals=path[-1:], title="3D")
    img = image.imread(out)
    assert img.shape[1] > 2.5 * img.shape[0]  # the sections side by side
    with pytest.raises(ValueError, match="3D worlds"):
        from helpers import open_room

        plot_world_3d(open_room(), tmp_path / "x.png")


def test_the_sections_of_a_two_storey_world_cover_both_storeys():
    import numpy as np

    from fbnt_ompl.core.plot import slice_heights
    from fbnt_ompl.core.world import GridWorld

    occ = np.zeros((20, 20, 30), bool)
    occ[:, :, 0] = True  # the ground floor
    occ[:, :, 14:16] = True  # the floor between the storeys (1.4-1.6 m)
    occ[2:6, 2:6, 14:16] = False  # a shaft through it
    occ[:, :, 29] = True  # the roof
    world = GridWorld(occupied=occ, resolution=0.1, origin=np.zeros(3), name="storeys")
    zs = slice_heights(world, 4)
    assert np.sum(zs < 1.4) == 2 and np.sum(zs > 1.6) == 2  # two sections through each storey
    assert np.all((zs > 0.1) & (zs < 2.9))
