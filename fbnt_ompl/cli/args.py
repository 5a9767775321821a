"""Argument types and options shared by the ``fbnt-ompl`` sub-commands (argparse only, no heavy imports).

Each type turns bad text into ``argparse.ArgumentTypeError``, which the CLI reports as one line with
exit code 2 (see :mod:`fbnt_ompl.cli.commands`).
"""

from __future__ import annotations

import argparse
import math
import re

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.robot import ROBOT_RADIUS  # noqa: F401 (the flags' default, for the commands)

MAX_TIME_LIMIT = 1e6
"""Longest time limit in seconds (11.6 days); OMPL's timed termination overflows far beyond it."""
MAX_QUERIES = 1_000_000
"""Most queries one command samples."""
MAX_SEED = 2**32 - 1
"""Seeds are unsigned 32-bit (OMPL's and numpy's common range)."""


def number(kind: str, allow_zero: bool = False, at_most: float | None = None, at_least: float | None = None):
    """A finite positive float (``allow_zero``: >= 0), at most ``at_most`` and at least ``at_least``."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} {text!r}: expected a number") from None
        expected = "a finite number >= 0" if allow_zero else "a finite positive number"
        if not math.isfinite(v) or not (v >= 0 if allow_zero else v > 0):
            raise argparse.ArgumentTypeError(f"{kind} {text}: expected {expected}")
        if at_most is not None and v > at_most:
            raise argparse.ArgumentTypeError(f"{kind} {text}: expected at most {at_most:g}")
        if at_least is not None and v < at_least:
            raise argparse.ArgumentTypeError(f"{kind} {text}: expected at least {at_least:g}")
        return v

    return parse


def count(kind: str, minimum: int = 1, maximum: int = MAX_QUERIES):
    """An integer in ``[minimum, maximum]``."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{kind} {text!r}: expected a whole number") from None
        if not minimum <= v <= maximum:
            raise argparse.ArgumentTypeError(f"{kind} {text}: expected a whole number from {minimum} to {maximum:,}")
        return v

    return parse


seed = count("seed", 0, MAX_SEED)
"""A seed: an integer from 0 to 2^32 - 1."""
time_limit = number("time limit", at_most=MAX_TIME_LIMIT)
"""Seconds per query: finite, positive, at most :data:`MAX_TIME_LIMIT`."""
robot_radius = number("robot radius", at_most=1e3)
"""Metres: finite, positive."""


def heuristic_scale(text: str):
    """A finite positive factor, or ``'auto'``."""
    return "auto" if text == "auto" else number("heuristic scale")(text)


def is_count(text: str) -> bool:
    """Whether ``--queries TEXT`` is a number (of seeded queries) rather than a file."""
    return re.fullmatch(r"\s*[+-]?\d+\s*", text) is not None


def queries_or_count(text: str) -> str:
    """``--queries``: a number of seeded queries (checked here) or a file (checked when read)."""
    if is_count(text):
        count("number of queries")(text)
    return text


def add_map_arguments(p: argparse.ArgumentParser) -> None:
    """MAP and the options of how a map file is read (``--cell-size``, ``--slice-height``, ``--unknown-free``)."""
    p.add_argument("map", help="a shipped map name (see 'fbnt-ompl maps') or a .yaml/.map/.obj/.stl/.ply file")
    p.add_argument("--cell-size", type=number("cell size"), default=None,
                   help="metres per cell for Moving AI .map grids (default 1)")
    p.add_argument("--slice-height", type=float, default=None, help="plan in the 2D slice of a mesh at this height (m)")
    p.add_argument("--unknown-free", action="store_true", help="treat unknown cells of ROS maps as free")


def load_map_from_args(args: argparse.Namespace):
    """The world named by :func:`add_map_arguments`' options."""
    from fbnt_ompl.core.maps import load_map

    if args.slice_height is not None and not math.isfinite(args.slice_height):
        raise InputError(f"--slice-height {args.slice_height}: expected a finite height in metres")
    return load_map(args.map, cell_size=args.cell_size, slice_height=args.slice_height,
                    unknown_is_free=args.unknown_free)
