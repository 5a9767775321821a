"""fbnt_ompl: FB-NTFields (Liu et al., arXiv 2506.12742) inside OMPL.

Importing the package is cheap: numpy, torch and OMPL load only with the modules that need them
(OMPL always through :mod:`fbnt_ompl.ompl`, which applies the ``ompl==1.7.0`` wheel fix first), so
the command line can answer Ctrl-C from its first moment and the core works without OMPL.
"""

import logging

__version__ = "0.1.0"
__all__ = ["GridWorld", "__version__"]

logging.getLogger(__name__).addHandler(logging.NullHandler())


def __getattr__(name: str):
    if name == "GridWorld":
        from fbnt_ompl.core.world import GridWorld

        return GridWorld
    raise AttributeError(f"module 'fbnt_ompl' has no attribute {name!r}")
