"""Plan many queries on one map with one planner and judge every path with the validator.

This is what ``fbnt-ompl plan`` runs; records follow the CLI contract::

    {"start", "goal", "planner", "status", "time_s", "path", "length", "valid", "min_clearance"}
"""

from __future__ import annotations

import logging
import time
from typing import Optional

import numpy as np

from fbnt_ompl._ompl import ou
from fbnt_ompl.errors import InputError
from fbnt_ompl.ompl_setup import make_simple_setup
from fbnt_ompl.planners import make_planner, plan_query
from fbnt_ompl.planners.sampling import WrappedPlanner
from fbnt_ompl.queries import check_query, sample_queries
from fbnt_ompl.validate import Validator
from fbnt_ompl.world import GridWorld

log = logging.getLogger(__name__)


OPTIMISING = ("bitstar", "aitstar", "eitstar", "lazyprmstar", "rrtstar")
"""Planners that take a heuristic (``--heuristic euclidean|fbnt``)."""

_OMPL_SEED: Optional[int] = None


LEARNED_HEURISTIC_PLANNERS = ("aitstar", "eitstar", "lazyprmstar", "rrtstar")
"""Planners that take the learned heuristic. BIT* is left out: in ompl 1.7.0 it segfaults in
``BITstar::publishSolution`` with a Python objective whose heuristic is the learned field (seen on 5 of 6
seeds; scaled Euclidean heuristics in Python ran fine). The trigger is that T over-estimates the length of
short straight edges near walls (slow speed there), i.e. ``motionCostHeuristic > motionCost``, even at scale
0.5; clamping it to the Euclidean length stopped the crashes (12 of 12 solves), but this BIT* never called
the cost-to-go heuristic, so nothing learned would be left for it."""


def make_objective(ss, heuristic: str, model=None, scale: float = 1.0, planner: Optional[str] = None):
    """Path length with the default (Euclidean) heuristic, or with the learned cost-to-go."""
    si = ss.getSpaceInformation()
    if heuristic == "fbnt" and planner is not None and planner not in LEARNED_HEURISTIC_PLANNERS:
        raise InputError(f"planner {planner} with the learned heuristic crashes ompl 1.7.0 (segfault in "
                         f"BITstar::publishSolution); use one of {', '.join(LEARNED_HEURISTIC_PLANNERS)}")
    if heuristic == "fbnt":
        from fbnt_ompl.objectives import FBNTCostToGo

        return FBNTCostToGo(si, model, scale=scale)
    from fbnt_ompl._ompl import ob

    return ob.PathLengthOptimizationObjective(si)


def seed_ompl(seed: int) -> None:
    """Seed OMPL's global RNG once per process (OMPL refuses to reseed after sampling started)."""
    global _OMPL_SEED
    if _OMPL_SEED is None:
        ou.RNG.setSeed(int(seed) + 1)  # OMPL's seed must be non-zero
        _OMPL_SEED = int(seed)
    elif _OMPL_SEED != int(seed):
        log.warning("OMPL was seeded with %d already in this process; seed %d is ignored", _OMPL_SEED, seed)


def warm_up_roadmap(ss, planner, n_queries: int = 5, time_limit: float = 5.0, seed: int = 0) -> float:
    """Grow a roadmap planner's graph on ``n_queries`` seeded warm-up queries; returns the seconds spent.

    The paper excludes roadmap construction from planning time; this time is reported separately.
    Planners that keep no roadmap are left alone (0 s). ``planner`` becomes ``ss``'s planner.
    """
    if not (isinstance(planner, WrappedPlanner) and planner.keep_roadmap) or n_queries <= 0:
        return 0.0
    world, radius = ss.fbnt_world, ss.fbnt_collision.robot_radius
    warm = sample_queries(world, radius, n_queries, seed=seed + 7919, collision=ss.fbnt_collision)
    ss.setPlanner(planner)
    d = world.dim
    t0 = time.perf_counter()
    for q in warm:
        plan_query(ss, q[:d], q[d:], time_limit)
    seconds = time.perf_counter() - t0
    log.info("%s roadmap: %s milestones in %.2f s", planner.getName(), planner.milestoneCount(), seconds)
    return seconds


class PlanSession:
    """One map, one robot, one planner: set up once, then queried (OMPL style)."""

    def __init__(self, world: GridWorld, robot_radius: float, planner: str, seed: int = 0,
                 heuristic: str = "euclidean", model=None, heuristic_scale: float = 1.0, force: bool = False,
                 **planner_options):
        if not robot_radius > 0:
            raise InputError(f"robot radius {robot_radius}: expected a positive number of metres")
        seed_ompl(seed)
        self.world = world
        self.robot_radius = float(robot_radius)
        self.name = planner
        self.seed = int(seed)
        self.ss = make_simple_setup(world, robot_radius)
        self.validator = Validator(world, robot_radius, collision=self.ss.fbnt_collision)
        self.model = None
        """The trained field (for ``fbnt`` or the ``fbnt`` heuristic), or None."""
        if planner == "fbnt" or heuristic == "fbnt":
            if model is None:
                raise InputError(f"planner '{planner}' with heuristic '{heuristic}' needs --model MODEL.pt")
            from fbnt_ompl.planners.fbnt import load_model

            self.model = load_model(model, world, robot_radius, force=force)
        if heuristic not in ("euclidean", "fbnt"):
            raise InputError(f"heuristic {heuristic!r}: expected 'euclidean' or 'fbnt'")
        self.heuristic = heuristic
        if heuristic_scale == "auto" and self.model is not None:
            from fbnt_ompl.objectives import calibrate_scale

            heuristic_scale = calibrate_scale(self.model, world, robot_radius, seed=seed)
            log.info("learned heuristic scale calibrated to %.3f", heuristic_scale)
        self.heuristic_scale = float(heuristic_scale) if heuristic_scale != "auto" else 1.0
        """Factor on the learned heuristic (``"auto"``: calibrated on held-out pairs)."""
        self.objective = (make_objective(self.ss, heuristic, self.model, self.heuristic_scale, planner)
                          if planner in OPTIMISING else None)
        """The planner's own objective (asymptotically optimal planners only)."""
        if self.objective is not None:
            planner_options["objective"] = self.objective
        if planner == "fbnt":
            planner_options["model"] = self.model
        try:
            self.planner = make_planner(planner, self.ss, **planner_options)
        except ValueError as exc:
            raise InputError(str(exc)) from None
        self.ss.setPlanner(self.planner)
        self.roadmap_time_s = 0.0
        """Seconds spent building a roadmap before the timed queries (LazyPRM, PRM), else 0."""

    def check_query(self, start, goal, index: Optional[int] = None) -> None:
        """Raise :class:`InputError` when the start or goal is outside the map or in collision."""
        check_query(self.world, self.ss.fbnt_collision, start, goal, index)

    def build_roadmap(self, n_queries: int = 5, time_limit: float = 5.0) -> float:
        """Grow a roadmap planner's graph on seeded warm-up queries (see :func:`warm_up_roadmap`)."""
        self.roadmap_time_s += warm_up_roadmap(self.ss, self.planner, n_queries, time_limit, self.seed)
        return self.roadmap_time_s

    def solve(self, start, goal, time_limit: float) -> dict:
        """Plan one query and return its record, judged by the validator."""
        rec = plan_query(self.ss, start, goal, time_limit)
        path = rec["path"]
        verdict = self.validator(path, start, goal) if len(path) else None
        return {
            "start": rec["start"],
            "goal": rec["goal"],
            "planner": self.name,
            "status": rec["status"],
            "time_s": rec["time_s"],
            "path": np.round(path, 6).tolist(),
            "length": verdict.length if verdict else 0.0,
            "valid": bool(verdict.valid) if verdict else False,
            "min_clearance": verdict.min_clearance if verdict and np.isfinite(verdict.min_clearance) else None,
            **({"reason": verdict.reason} if verdict and not verdict.valid else {}),
        }


def summarise(records: list[dict]) -> dict:
    """Success rate (validated only), median/mean time and mean length of valid paths."""
    ok = [r for r in records if r["valid"]]
    times = [r["time_s"] for r in records]
    return {
        "queries": len(records),
        "success": len(ok) / len(records) if records else 0.0,
        "median_time_s": float(np.median(times)) if times else float("nan"),
        "mean_time_s": float(np.mean(times)) if times else float("nan"),
        "mean_length": float(np.mean([r["length"] for r in ok])) if ok else float("nan"),
    }
