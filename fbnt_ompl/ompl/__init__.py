"""The one place the package imports OMPL through.

The ``ompl==1.7.0`` wheel loads a second copy of ``libompl`` through ``ompl.dll_loader``;
the two copies free the same globals at interpreter exit (double free, exit code 134/139).
Disabling the loader before importing the submodules keeps the process exit code honest.
Every other module does ``from fbnt_ompl.ompl import ob, og, ot``.
"""

import ompl

ompl.dll_loader = lambda lib, path: None  # must run before importing ompl.base etc.

from ompl import base as ob  # noqa: E402
from ompl import geometric as og  # noqa: E402
from ompl import tools as ot  # noqa: E402
from ompl import util as ou  # noqa: E402

__all__ = ["ob", "og", "ot", "ou", "set_log_level"]


def set_log_level(level: str = "warn") -> None:
    """Set OMPL's console log level: one of ``debug``, ``info``, ``warn``, ``error``, ``none``."""
    levels = {
        "debug": ou.LOG_DEBUG,
        "info": ou.LOG_INFO,
        "warn": ou.LOG_WARN,
        "error": ou.LOG_ERROR,
        "none": ou.LOG_NONE,
    }
    if level not in levels:
        raise ValueError(f"OMPL log level {level!r}: expected one of {sorted(levels)}")
    ou.setLogLevel(levels[level])
