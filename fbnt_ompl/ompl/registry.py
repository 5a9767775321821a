"""The planner vocabulary, declared once: planner, heuristic and objective names, and what each planner takes.

Every list of names in the package, the command line, the sweep specs and the benchmark scripts comes from here.
OMPL's classes for the sampling planners are in :data:`fbnt_ompl.ompl.planners.sampling.SAMPLING`, keyed by :data:`SAMPLING_PLANNERS`.
"""

from __future__ import annotations

from fbnt_ompl.field.config import METHODS

SAMPLING_PLANNERS = {"rrtconnect": "RRTConnect", "lazyprm": "LazyPRM", "lazyprmstar": "LazyPRMstar",
                     "bitstar": "BITstar", "aitstar": "AITstar", "eitstar": "EITstar", "prm": "PRM",
                     "rrtstar": "RRTstar"}
"""OMPL's own planners: CLI name -> class name in ``ompl.geometric``."""

PLANNER_SETTINGS: dict[str, dict[str, str]] = {
    "aitstar": {"samples_per_batch": "500"},
}
"""Declared parameters of OMPL's planners that differ from OMPL's defaults, by CLI name; the same on every map.

- AIT* ``samples_per_batch`` 500 (OMPL: 100). OMPL's default suits problems the size of its demos; on an office
  floor AIT* solves more queries in the same time with larger batches, best at 500 of 100-1000 (Willow Garage, length objective, 20 seeded queries, 5 s: 11 solved against 9 as
  ``fbnt-ompl plan`` runs them, 15 against 9 with the planner straight on the scene; the small house: 20 against
  20; benchmarks/README.md, issue 27).

BIT*, EIT*, LazyPRM*, RRT*, RRTConnect, LazyPRM and PRM run with OMPL's defaults (measured: EIT* with
``batch_size`` 500 solves 16 of the same 20 against 15 straight on the scene, within the spread of seeds). Every planner's settings are
written into the benchmark logs.
"""

FIELD_PLANNERS = METHODS
"""Descent planners of a trained field, one per representation (``fbnt-ompl train --method``)."""

PLANNER_NAMES = {"fbnt": "FBNT", "ntfields": "NTFields", "pntfields": "PNTFields"}
"""The field planners' OMPL names, by :data:`FIELD_PLANNERS` key: what a benchmark summary calls a field
(``<NAME> training time [s]``, ``<NAME> parameters``)."""

GRID_PLANNERS = ("fmm", "gridastar")
"""Baselines on the planning grid that need no training: fast marching on the travel time
(:mod:`~fbnt_ompl.ompl.planners.fmm`) and A* on a costmap (:mod:`~fbnt_ompl.ompl.planners.gridastar`), both
under the TSDF speed by default (``--fmm-speed unit``: length)."""

PLANNERS = tuple(SAMPLING_PLANNERS) + GRID_PLANNERS + FIELD_PLANNERS
"""Every planner name the CLI accepts."""

BASELINE_PLANNERS = ("rrtconnect", "lazyprm", "fmm")
"""The paper's baselines of the learned planner: OMPL's RRTConnect and LazyPRM (with smoothing) and fast marching
on the grid."""

DEFAULT_PLANNERS = ",".join(("fbnt",) + BASELINE_PLANNERS)
"""What a benchmark runs unless told (``fbnt-ompl bench --planners``, a sweep's ``bench.planners``): the learned
planner and :data:`BASELINE_PLANNERS`."""

DEMO_PLANNERS = ("fbnt+raw,fbnt,fbnt+repair,rrtconnect,rrtconnect+refine,lazyprm,lazyprm+refine,fmm,fmm+refine,"
                 "gridastar,gridastar+refine")
"""The demo's planners (``fbnt-ompl demo``), each raw and refined: the learned planner's descent as found and refined
(its default), OMPL's samplers with their simplifier and with the refiner too, and the grid baselines."""

ROADMAP_PLANNERS = ("lazyprm", "lazyprmstar", "prm")
"""Planners that build a roadmap; those not :data:`OPTIMISING` keep it across the queries of a map (only their
query is cleared between queries), so their runs depend on the queries before them."""

REFINE = "refine"
"""The suffix that refines a planner's exact solutions (``rrtconnect+refine``, ``plan --refine``): the fbnt
planner's refiner (:mod:`fbnt_ompl.descent.refine`: shortcuts, then an elastic band on the TSDF speed) inside the
planner's solve. The field planners refine by default; ``+raw`` (``plan --no-refine``) returns their descent's
path as found."""

RAW = "raw"
"""The suffix of a field planner without its refinement (``fbnt+raw``)."""


def sampling_key(key: str) -> str:
    """The name OMPL's random seeds are drawn under for the benchmark key ``key``: the key without ``+refine`` or
    ``+raw``, so a planner and its refined variant sample the same roadmap and paths and differ only by the
    refinement."""
    for suffix in (REFINE, RAW):
        key = key.removesuffix(f"+{suffix}")
    return key

SMOOTHED = ("rrtconnect", "lazyprm", "prm")
"""Planners whose paths are simplified after the solve (the paper's "with smoothing")."""

OPTIMISING = ("bitstar", "aitstar", "eitstar", "lazyprmstar", "rrtstar")
"""Planners that take a heuristic (``--heuristic euclidean|fbnt``) and an objective, the learned T included."""

LEARNED_HEURISTIC_PLANNERS = OPTIMISING
"""Planners that take the learned heuristic (all optimising ones)."""

UNSEEDABLE = ("aitstar",)
"""Planners refused with ``fbnt-seed``: seeded AIT* took 20 s per 5 s query on Willow Garage and Atkinson 1F (the
base objective's rejection sampler, which AIT* asks for without limit; benchmarks/README.md, issue 25)."""

ESTIMATE_READERS = ("eitstar",)
"""The planners that read ``motionCostBestEstimate``, so that ``fbnt-estimate`` changes their search (OMPL 1.7.0
sources: only EIT*'s queues and reverse search)."""

HEURISTICS = ("euclidean", "fbnt", "fbnt-estimate", "fbnt-seed")
"""How the optimising planners use the field (``--heuristic``): ``euclidean`` the admissible Euclidean bound
alone; ``fbnt`` the learned T as the admissible heuristic (scaled by ``--heuristic-scale``); ``fbnt-estimate`` the
Euclidean bound for pruning and the learned T as OMPL's best estimate of a motion's cost
(``motionCostBestEstimate``, which EIT* orders its search by; the other planners do not read it);
``fbnt-seed`` the Euclidean bound, with the learned planner's path of the query handed to the planner as its
first samples (:mod:`fbnt_ompl.ompl.seeding`)."""

LEARNED_HEURISTICS = ("fbnt", "fbnt-estimate", "fbnt-seed")
"""The :data:`HEURISTICS` that need a trained field."""

OBJECTIVES = ("length", "time")
"""Objectives of the optimising planners: path length (metres), or travel time under the TSDF speed (seconds,
:class:`fbnt_ompl.ompl.objectives.TravelTimeObjective`, the objective the learned T is the cost-to-go of)."""
