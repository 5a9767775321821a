"""OMPL's own planners behind one factory, and the per-query solve used by the CLI.

RRTConnect and LazyPRM are run as in the paper's "with smoothing" rows: OMPL's path
simplification runs after the solve, inside the timed interval. LazyPRM keeps its roadmap
across the queries of one map: between queries only ``clearQuery()`` is called.
"""

from __future__ import annotations

import logging
import time
from typing import Callable

import numpy as np

from fbnt_ompl._ompl import ob, og
from fbnt_ompl.ompl_setup import path_to_array, to_state

log = logging.getLogger(__name__)

SAMPLING: dict[str, Callable] = {
    "rrtconnect": og.RRTConnect,
    "lazyprm": og.LazyPRM,
    "lazyprmstar": og.LazyPRMstar,
    "bitstar": og.BITstar,
    "aitstar": og.AITstar,
    "eitstar": og.EITstar,
    "prm": og.PRM,
    "rrtstar": og.RRTstar,
}
"""OMPL planners by CLI name."""

PLANNERS = tuple(SAMPLING) + ("fmm", "fbnt")
"""Every planner name the CLI accepts."""

SMOOTHED = ("rrtconnect", "lazyprm", "prm")
"""Planners whose paths are simplified after the solve (the paper's "with smoothing")."""

_STATUS = {
    ob.PlannerStatus.EXACT_SOLUTION: "exact",
    ob.PlannerStatus.APPROXIMATE_SOLUTION: "approximate",
    ob.PlannerStatus.TIMEOUT: "timeout",
    ob.PlannerStatus.INVALID_START: "invalid_start",
    ob.PlannerStatus.INVALID_GOAL: "invalid_goal",
    ob.PlannerStatus.CRASH: "crash",
    ob.PlannerStatus.ABORT: "abort",
    ob.PlannerStatus.INFEASIBLE: "infeasible",
    ob.PlannerStatus.UNRECOGNIZED_GOAL_TYPE: "unrecognized_goal",
}


def status_name(status) -> str:
    """The CLI's lower-case name of an ``ob.PlannerStatus`` (or of the status a solve returned)."""
    code = getattr(status, "getStatus", None)
    key = code() if callable(code) else status
    for k, v in _STATUS.items():
        if k == key:
            return v
    return "unknown"


def make_planner(name: str, ss: og.SimpleSetup, **options) -> ob.Planner:
    """A planner called ``name`` for ``ss``'s space information.

    ``fmm`` takes ``world``, ``robot_radius`` and the :class:`~fbnt_ompl.planners.fmm.FMMPlanner`
    options; ``fbnt`` takes ``model``. OMPL planners take no options here.
    """
    si = ss.getSpaceInformation()
    if name in SAMPLING:
        planner = SAMPLING[name](si)
        return planner
    if name == "fmm":
        from fbnt_ompl.planners.fmm import FMMPlanner

        return FMMPlanner(si, ss.fbnt_world, ss.fbnt_collision.robot_radius, **options)
    if name == "fbnt":
        from fbnt_ompl.planners.fbnt import FBNTPlanner

        options.setdefault("world", ss.fbnt_world)
        options.setdefault("robot_radius", ss.fbnt_collision.robot_radius)
        return FBNTPlanner(si, **options)
    raise ValueError(f"planner {name!r}: expected one of {', '.join(PLANNERS)}")


ROADMAP_TYPES = (og.LazyPRM, og.LazyPRMstar, og.PRM)
"""Planners that keep a roadmap across queries: only their query is cleared between queries."""


def reset_query(planner: ob.Planner) -> None:
    """Forget the last query, keeping what carries over (a roadmap, a trained field).

    In the 1.7.0 bindings ``clearQuery()`` recurses forever on planners that do not override it
    (RRTConnect, BIT*, AIT*, RRT*): those hold nothing worth keeping across queries and get ``clear()``.
    """
    if isinstance(planner, ROADMAP_TYPES) or type(planner).__module__.startswith("fbnt_ompl"):
        planner.clearQuery()
    else:
        planner.clear()


def plan_query(ss: og.SimpleSetup, start, goal, time_limit: float, simplify: bool) -> dict:
    """Solve one query with the planner already set on ``ss``; the record of the CLI contract (no verdict yet).

    The planner keeps what it built (a roadmap) across calls; only the query is cleared. Returns
    ``start``, ``goal``, ``status``, ``time_s`` (solve plus simplification, seconds) and ``path``.
    """
    planner = ss.getPlanner()
    reset_query(planner)
    ss.getProblemDefinition().clearSolutionPaths()
    space = ss.getStateSpace()
    s, g = to_state(space, start), to_state(space, goal)
    ss.setStartAndGoalStates(s, g)
    t0 = time.perf_counter()
    try:
        result = ss.solve(float(time_limit))
        status = status_name(result)
        path = None
        if status in ("exact", "approximate"):
            if simplify and status == "exact":
                ss.simplifySolution(max(0.0, float(time_limit) - (time.perf_counter() - t0)))
            path = path_to_array(ss.getSolutionPath(), len(start))
    except Exception as exc:  # a planner bug must not lose the other queries
        log.error("planner %s crashed: %s", planner.getName(), exc)
        status, path = "crash", None
    elapsed = time.perf_counter() - t0
    return {
        "start": [float(v) for v in start],
        "goal": [float(v) for v in goal],
        "status": status,
        "time_s": float(elapsed),
        "path": np.zeros((0, len(start))) if path is None else path,
    }
