"""The planner vocabulary, declared once: planner, heuristic and objective names, and what each planner takes.

Every list of names in the package, the command line and the sweep specs comes from here. OMPL's classes for the
sampling planners are in :data:`fbnt_ompl.ompl.planners.sampling.SAMPLING`, keyed by :data:`SAMPLING_PLANNERS`.
"""

from __future__ import annotations

from fbnt_ompl.field.config import METHODS

SAMPLING_PLANNERS = {"rrtconnect": "RRTConnect", "lazyprm": "LazyPRM", "lazyprmstar": "LazyPRMstar",
                     "bitstar": "BITstar", "aitstar": "AITstar", "eitstar": "EITstar", "prm": "PRM",
                     "rrtstar": "RRTstar"}
"""OMPL's own planners: CLI name -> class name in ``ompl.geometric``."""

FIELD_PLANNERS = METHODS
"""Descent planners of a trained field, one per representation (``fbnt-ompl train --method``)."""

PLANNERS = tuple(SAMPLING_PLANNERS) + ("fmm",) + FIELD_PLANNERS
"""Every planner name the CLI accepts."""

SMOOTHED = ("rrtconnect", "lazyprm", "prm")
"""Planners whose paths are simplified after the solve (the paper's "with smoothing")."""

OPTIMISING = ("bitstar", "aitstar", "eitstar", "lazyprmstar", "rrtstar")
"""Planners that take a heuristic (``--heuristic euclidean|fbnt``) and an objective, the learned T included."""

LEARNED_HEURISTIC_PLANNERS = OPTIMISING
"""Planners that take the learned heuristic (all optimising ones)."""

HEURISTICS = ("euclidean", "fbnt")
"""Heuristics of the optimising planners: the admissible Euclidean bound, or the learned T."""

OBJECTIVES = ("length", "time")
"""Objectives of the optimising planners: path length (metres), or travel time under the TSDF speed (seconds,
:class:`fbnt_ompl.ompl.objectives.TravelTimeObjective`, the objective the learned T is the cost-to-go of)."""
