"""Plan many queries on one map with one planner and judge every path with the validator.

This is what ``fbnt-ompl plan`` runs. Each query gives one :class:`~fbnt_ompl.ompl.records.RunRecord` (the
benchmark's record); ``plan --json`` writes it in the CLI contract's form (``RunRecord.plan_dict``)::

    {"start", "goal", "planner", "status", "time_s", "path", "length", "valid", "min_clearance"}
"""

from __future__ import annotations

import logging
import time
from typing import Optional

import numpy as np

from fbnt_ompl.ompl import ob, ou
from fbnt_ompl.ompl.records import RunRecord
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.ompl.planners import plan_query
from fbnt_ompl.ompl.planners.sampling import WrappedPlanner
from fbnt_ompl.core.queries import sample_queries
from fbnt_ompl.ompl.scene import PlannerSpec, Scene
from fbnt_ompl.core.world import GridWorld
from fbnt_ompl.ompl.registry import OPTIMISING

log = logging.getLogger(__name__)


_OMPL_SEED: Optional[int] = None


def seed_ompl(seed: int) -> None:
    """Seed OMPL's global RNG once per process (OMPL refuses to reseed after sampling started)."""
    global _OMPL_SEED
    if _OMPL_SEED is None:
        ou.RNG.setSeed(int(seed) + 1)  # OMPL's seed must be non-zero
        _OMPL_SEED = int(seed)
    elif _OMPL_SEED != int(seed):
        log.warning("OMPL was seeded with %d already in this process; seed %d is ignored", _OMPL_SEED, seed)


def reseed_ompl(seed: int, *keys) -> None:
    """Reseed OMPL's seed generator from ``seed`` and ``keys`` (e.g. a query index and a planner name).

    Every OMPL RNG made afterwards (a planner's sampler allocated in ``solve``) draws its seed from this
    generator, so a run seeded by (seed, query, planner) samples the same whatever ran before it in the
    process: a benchmark split into shards gives the runs a serial one gives. OMPL reports reseeding after
    sampling started as an error that does not apply here; it is silenced for the call.
    """
    import zlib

    value = zlib.crc32(repr((int(seed), *keys)).encode()) % 2_147_483_646 + 1  # OMPL's seed must be non-zero
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    try:
        ou.RNG.setSeed(value)
    finally:
        ou.setLogLevel(level)


def warm_up_roadmap(scene, planner, n_queries: int = 5, time_limit: float = 5.0, seed: int = 0) -> float:
    """Grow a roadmap planner's graph on ``n_queries`` seeded warm-up queries; returns the seconds spent.

    The paper excludes roadmap construction from planning time; this time is reported separately.
    Planners that keep no roadmap are left alone (0 s). ``planner`` becomes the scene's planner.
    """
    if not (isinstance(planner, WrappedPlanner) and planner.keep_roadmap) or n_queries <= 0:
        return 0.0
    warm = sample_queries(scene.world, scene.robot_radius, n_queries, seed=seed + 7919, collision=scene.collision)
    scene.ss.setPlanner(planner)
    d = scene.world.dim
    t0 = time.perf_counter()
    for q in warm:
        plan_query(scene.ss, q[:d], q[d:], time_limit)
    seconds = time.perf_counter() - t0
    log.info("%s roadmap: %s milestones in %.2f s", planner.getName(), planner.milestoneCount(), seconds)
    return seconds


class PlanSession:
    """One map, one robot, one planner: set up once, then queried (OMPL style).

    The :class:`~fbnt_ompl.ompl.scene.Scene` (``self.scene``) holds the map, the collision model (``collision``: one
    already built, else built here), the validator, the OMPL setup and the model; the planner is built from a
    :class:`~fbnt_ompl.ompl.scene.PlannerSpec`.
    """

    def __init__(self, world: GridWorld, robot_radius: float, planner: str, seed: int = 0,
                 heuristic: str = "euclidean", model=None, heuristic_scale: float = 1.0, force: bool = False,
                 objective: str = "length", collision=None, refine: Optional[bool] = None, **planner_options):
        spec = PlannerSpec(planner, heuristic, objective, planner_options, refine=refine)
        spec.check()
        if spec.needs_model and model is None:
            raise InputError(f"planner '{planner}' with heuristic '{heuristic}' needs --model MODEL.pt")
        seed_ompl(seed)
        self.scene = Scene.build(world, robot_radius, model=model if spec.needs_model else None, force=force,
                                 collision=collision)
        """The map, robot, collision model, validator, OMPL setup and trained field."""
        self.spec = spec
        """What the planner is (name, heuristic, objective, options)."""
        self.seed = int(seed)
        self.heuristic_scale = self.scene.heuristic_scale(heuristic_scale, objective, seed) \
            if heuristic == "fbnt" else 1.0
        """Factor on the learned heuristic (``"auto"``: calibrated on held-out pairs)."""
        self.planner = spec.build(self.scene, self.heuristic_scale, seed)
        self.scene.ss.setPlanner(self.planner)
        self.roadmap_time_s = 0.0
        """Seconds spent building a roadmap before the timed queries (LazyPRM, PRM), else 0."""

    @property
    def name(self) -> str:
        """The planner's name (``--planner``)."""
        return self.spec.name

    @property
    def objective(self):
        """The optimising planner's own objective, or None (planners that only find a path)."""
        return getattr(self.planner, "objective", None) if self.spec.name in OPTIMISING else None

    @property
    def objective_name(self) -> str:
        """``length`` or ``time`` (see :data:`OBJECTIVES`)."""
        return self.spec.objective

    @property
    def validator(self):
        """The scene's :class:`~fbnt_ompl.core.validate.Validator`."""
        return self.scene.validator

    @property
    def ss(self):
        """The scene's OMPL ``SimpleSetup``."""
        return self.scene.ss

    @property
    def model(self):
        """The trained field (for ``fbnt`` or the ``fbnt`` heuristic), or None."""
        return self.scene.model

    def check_query(self, start, goal, index: Optional[int] = None) -> None:
        """Raise :class:`InputError` when the start or goal is outside the map or in collision."""
        self.scene.check_query(start, goal, index)

    def build_roadmap(self, n_queries: int = 5, time_limit: float = 5.0) -> float:
        """Grow a roadmap planner's graph on seeded warm-up queries (see :func:`warm_up_roadmap`)."""
        self.roadmap_time_s += warm_up_roadmap(self.scene, self.planner, n_queries, time_limit, self.seed)
        return self.roadmap_time_s

    def solve(self, start, goal, time_limit: float) -> dict:
        """Plan one query and return its record (:meth:`~fbnt_ompl.ompl.records.RunRecord.plan_dict`), judged by
        the validator."""
        return self.solve_record(start, goal, time_limit).plan_dict()

    def solve_record(self, start, goal, time_limit: float) -> RunRecord:
        """Plan one query; its :class:`~fbnt_ompl.ompl.records.RunRecord`, judged by the validator."""
        got = plan_query(self.scene.ss, start, goal, time_limit)
        status = got["status"]
        rec = RunRecord(query=-1, planner=self.name, status=status, time=got["time_s"],
                        exact=status == ob.PlannerStatus.EXACT_SOLUTION,
                        approximate=status == ob.PlannerStatus.APPROXIMATE_SOLUTION,
                        crashed=status == ob.PlannerStatus.CRASH, start=got["start"], goal=got["goal"])
        return rec.judge(got["path"], self.scene.validator, start, goal)


def plan_summary(records: list[dict]) -> dict:
    """Success rate (validated only), median/mean time and mean length of valid paths of ``plan`` records."""
    ok = [r for r in records if r["valid"]]
    times = [r["time_s"] for r in records]
    return {
        "queries": len(records),
        "success": len(ok) / len(records) if records else 0.0,
        "median_time_s": float(np.median(times)) if times else float("nan"),
        "mean_time_s": float(np.mean(times)) if times else float("nan"),
        "mean_length": float(np.mean([r["length"] for r in ok])) if ok else float("nan"),
    }
