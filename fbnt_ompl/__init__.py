"""fbnt_ompl: FB-NTFields (Liu et al., arXiv 2506.12742) inside OMPL.

Importing the package imports OMPL once through :mod:`fbnt_ompl._ompl`, which applies the
``ompl==1.7.0`` wheel fix so processes exit with their true codes.
"""

import logging

from fbnt_ompl import _ompl  # noqa: F401  (applies the OMPL wheel fix first)
from fbnt_ompl.world import GridWorld

__version__ = "0.1.0"
__all__ = ["GridWorld", "__version__"]

logging.getLogger(__name__).addHandler(logging.NullHandler())
