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
