"""OMPL's own planners behind one factory, and the per-query solve used by the CLI.

RRTConnect and LazyPRM are run as in the paper's "with smoothing" rows: OMPL's path
simplification runs after the solve, inside the timed interval. LazyPRM keeps its roadmap
across the queries of one map: between queries only ``clearQuery()`` is called.
"""

from __future__ import annotations

import logging
import time
from typing import Callable, Optional

import numpy as np

from fbnt_ompl.ompl import ob, og
from fbnt_ompl.ompl.registry import (FIELD_PLANNERS, PLANNER_SETTINGS, PLANNERS, ROADMAP_PLANNERS,  # noqa: F401
                                     SAMPLING_PLANNERS, SMOOTHED)
from fbnt_ompl.ompl.planners.base import PythonPlanner, ompl_settings
from fbnt_ompl.ompl.setup import path_to_array, to_state

log = logging.getLogger(__name__)

SAMPLING: dict[str, Callable] = {name: getattr(og, cls) for name, cls in SAMPLING_PLANNERS.items()}
"""OMPL's planner classes by CLI name (:data:`fbnt_ompl.ompl.registry.SAMPLING_PLANNERS`)."""

ROADMAP_TYPES = tuple(SAMPLING[name] for name in ROADMAP_PLANNERS)
"""OMPL's classes of :data:`~fbnt_ompl.ompl.registry.ROADMAP_PLANNERS`: those not given an objective keep their
roadmap across queries (only their query is cleared between queries)."""

def make_planner(name: str, scene, **options) -> ob.Planner:
    """A planner called ``name`` for a :class:`~fbnt_ompl.ompl.scene.Scene`.

    OMPL's planners come wrapped in a :class:`WrappedPlanner` (smoothing inside ``solve`` for
    :data:`SMOOTHED`, roadmap kept across queries, their own objective, a seeder). ``fmm`` and ``gridastar`` take
    the :class:`~fbnt_ompl.ompl.planners.fmm.FMMPlanner` and
    :class:`~fbnt_ompl.ompl.planners.gridastar.GridAStarPlanner` options; ``fbnt`` takes ``model`` and the
    :class:`~fbnt_ompl.ompl.planners.fbnt.FBNTPlanner` options. OMPL planners take ``objective`` (their own
    optimisation objective). :class:`~fbnt_ompl.ompl.scene.PlannerSpec` builds planners with their objective.
    """
    si = scene.si
    if name in SAMPLING:
        objective = options.pop("objective", None)
        seeder = options.pop("seeder", None)
        unseeded = options.pop("unseeded_objective", None)
        if options:
            raise ValueError(f"planner {name!r} takes no options {sorted(options)}")
        planner = SAMPLING[name](si)
        for key, value in PLANNER_SETTINGS.get(name, {}).items():
            if not planner.params().setParam(key, value):
                raise ValueError(f"planner {name!r} has no parameter {key!r}")
        keep = isinstance(planner, ROADMAP_TYPES) and objective is None
        return WrappedPlanner(si, planner, keep_roadmap=keep, smooth=name in SMOOTHED, objective=objective,
                              seeder=seeder, unseeded_objective=unseeded)
    if name == "fmm":
        from fbnt_ompl.ompl.planners.fmm import FMMPlanner

        return FMMPlanner(si, scene.world, scene.robot_radius, **options)
    if name == "gridastar":
        from fbnt_ompl.ompl.planners.gridastar import GridAStarPlanner

        if "costmap" not in options and "speed_cfg" not in options:  # the scene's costmap, built once per map
            options["costmap"] = scene.costmap(options.get("speed_model", "tsdf"))
        return GridAStarPlanner(si, scene.world, scene.robot_radius, **options)
    if name in FIELD_PLANNERS:
        from fbnt_ompl.ompl.planners.fbnt import FBNTPlanner

        options.setdefault("world", scene.world)
        options.setdefault("robot_radius", scene.robot_radius)
        return FBNTPlanner(si, method=name, **options)
    raise ValueError(f"planner {name!r}: expected one of {', '.join(PLANNERS)}")


class WrappedPlanner(PythonPlanner):
    """An OMPL planner with the two behaviours the paper's comparison needs, also inside ``ompl.tools.Benchmark``.

    ``keep_roadmap``: ``clear()`` (which Benchmark calls before every run) clears only the inner
    planner's query, so a LazyPRM/PRM roadmap carries over (the paper excludes its construction from
    planning time). ``smooth``: OMPL's path simplification runs inside ``solve`` on an exact solution,
    within the same termination condition (the paper's "with smoothing" rows). ``objective``: the
    inner planner solves a copy of the query under this objective (so planners with different
    heuristics share one ``SimpleSetup`` and one Benchmark); its solution is handed back. Before the inner
    planner runs, an invalid start or goal state is reported as ``INVALID_START`` / ``INVALID_GOAL``, and an
    exception raised inside ``solve`` (by a validity checker, say) is logged and reported as ``CRASH``.
    ``seeder`` (a :class:`~fbnt_ompl.ompl.seeding.FieldSeeder`, with an objective of
    :class:`~fbnt_ompl.ompl.objectives.SeedableTravelTimeObjective` or its length twin): each solve first asks it
    for seed states of the query, within the same termination condition, and the inner planner's samplers return
    them first (:class:`~fbnt_ompl.ompl.seeding.SeedInstaller`); a query it gives no seeds (its straight motion is
    valid, or the learned planner found no path) is solved under ``unseeded_objective`` (the Euclidean objective,
    whose informed sampler samples directly, where the seedable one rejects samples: on a straight optimum its
    informed set has no area and OMPL's rejection sampler would not return).
    Its :meth:`settings` are the inner planner's declared parameters and these.
    """

    SETTINGS = ("keep_roadmap", "smooth", "seeded")

    def __init__(self, si: ob.SpaceInformation, inner: ob.Planner, keep_roadmap: bool = False, smooth: bool = False,
                 objective: Optional[ob.OptimizationObjective] = None, seeder=None,
                 unseeded_objective: Optional[ob.OptimizationObjective] = None):
        super().__init__(si, inner.getName())
        self.inner = inner
        """The wrapped OMPL planner."""
        self.keep_roadmap = keep_roadmap
        """Keep the inner planner's roadmap across queries."""
        self.smooth = smooth
        """Simplify exact solutions inside ``solve``."""
        self.objective = objective
        """This planner's own optimisation objective (e.g. the learned cost-to-go), or None for the problem's."""
        self.seeder = seeder
        """The :class:`~fbnt_ompl.ompl.seeding.FieldSeeder` of each query's first samples, or None."""
        self.unseeded_objective = unseeded_objective
        """The objective of a query without seeds (None: :attr:`objective`)."""
        self.last_stats: dict = {}
        """Facts about the last seeded solve: seconds in the seeder, seeds offered and handed out."""
        self._installer = None

    @property
    def seeded(self) -> bool:
        """Whether each solve starts from the seeder's path."""
        return self.seeder is not None

    def setup(self) -> None:  # noqa: D102 (OMPL API)
        super().setup()
        if self.objective is None:  # with an own objective the inner planner is set up per query in solve()
            self.inner.setProblemDefinition(self.getProblemDefinition())
            if not self.inner.isSetup():
                self.inner.setup()

    def settings(self) -> dict[str, str]:
        """The inner planner's declared parameters, ``keep_roadmap``, ``smooth``, the objective's class and, when
        seeded, the seeds' spacing (metres)."""
        out = {**ompl_settings(self.inner), **super().settings()}
        out["objective"] = type(self.objective).__name__ if self.objective is not None else "problem's"
        if self.seeder is not None:
            out["seed_spacing"] = f"{self.seeder.spacing:g}"
        return out

    def _solve(self, ptc) -> ob.PlannerStatus:
        pdef = self.getProblemDefinition()
        invalid = self.invalid_query()
        if invalid is not None:
            return invalid
        seeds = self._seeds(ptc)
        objective = self.objective if seeds is not None or self.unseeded_objective is None \
            else self.unseeded_objective
        target = pdef if objective is None else self._own_query(pdef, objective)
        self.inner.setProblemDefinition(target)
        try:
            if target is not pdef or not self.inner.isSetup() or seeds is not None:
                self.inner.setup()
            status = self.inner.solve(ptc)
        finally:
            if seeds is not None:
                self._installer.remove()
                self.last_stats["seeds_used"] = self._installer.used
        code = status.getStatus()
        if self.smooth and code == ob.PlannerStatus.EXACT_SOLUTION:
            og.PathSimplifier(self._si).simplify(target.getSolutionPath(), ptc)
        if target is not pdef and target.hasSolution():
            pdef.addSolutionPath(target.getSolutionPath(), code == ob.PlannerStatus.APPROXIMATE_SOLUTION,
                                 target.getSolutionDifference(), self.getName())
        return status

    def _seeds(self, ptc):
        """With a seeder: its seed states of this query, installed on the state space (None without)."""
        if self.seeder is None:
            return None
        from fbnt_ompl.ompl.seeding import SeedInstaller

        start, goal = self.query()
        seeds = self.seeder(start, goal, ptc) if start is not None and goal is not None else None
        self.last_stats = {"seed_s": round(self.seeder.seconds, 6), "seeds": 0 if seeds is None else len(seeds)}
        if seeds is None or len(seeds) == 0:
            return None
        self._installer = self._installer or SeedInstaller(self._si.getStateSpace())
        self._installer.install(seeds)
        return seeds

    def _own_query(self, pdef: ob.ProblemDefinition, objective: ob.OptimizationObjective) -> ob.ProblemDefinition:
        """A copy of ``pdef``'s starts and goal under ``objective``."""
        own = ob.ProblemDefinition(self._si)
        for i in range(pdef.getStartStateCount()):
            own.addStartState(pdef.getStartState(i))
        own.setGoal(pdef.getGoal())
        own.setOptimizationObjective(objective)
        self.inner.clear()
        return own

    def clear(self) -> None:
        """Forget the last run: the query of a kept roadmap, else the whole inner planner, which is made anew
        with the same parameter values. OMPL's ``clear()`` keeps a planner's nearest-neighbour structure, whose
        pivots are drawn from an RNG made at ``setup()``, so a cleared planner's next run still depends on its
        earlier runs; a new one runs each query the same whatever came before (a benchmark split into shards
        gives the runs of a serial one)."""
        super().clear()
        self.last_stats = {}
        if self.keep_roadmap:
            self.inner.clearQuery()
        else:
            self.inner = renewed(self.inner, self._si)

    def clearQuery(self) -> None:  # noqa: N802, D102
        super().clearQuery()
        reset_query(self.inner)

    def getPlannerData(self, data) -> None:  # noqa: N802, D102
        # Only roadmap planners hand out their graph: in the 1.7.0 wheel, BIT*/AIT* getPlannerData leaves
        # vertices in a static set that is freed after Python has shut down (segfault at exit).
        if self.keep_roadmap:
            self.inner.getPlannerData(data)
        else:
            super().getPlannerData(data)
        self.add_properties(data, {**self.last_stats, **self.refine_stats})

    def milestoneCount(self) -> int:  # noqa: N802 (OMPL name)
        """Roadmap size of the inner planner (roadmap planners only)."""
        return self.inner.milestoneCount()


def renewed(planner: ob.Planner, si: ob.SpaceInformation) -> ob.Planner:
    """A new planner of ``planner``'s class and name with its declared parameter values (those that differ from a
    new one's: setting an unchanged deprecated one warns)."""
    fresh = type(planner)(si)
    fresh.setName(planner.getName())
    defaults = ompl_settings(fresh)
    for key, value in ompl_settings(planner).items():
        if defaults.get(key) != value:
            fresh.params().setParam(key, value)
    return fresh


def reset_query(planner: ob.Planner) -> None:
    """Forget the last query, keeping what carries over (a roadmap, a trained field).

    In the 1.7.0 bindings ``clearQuery()`` recurses forever on planners that do not override it
    (RRTConnect, BIT*, AIT*, RRT*): those hold nothing worth keeping across queries and get ``clear()``.
    """
    if isinstance(planner, ROADMAP_TYPES) or type(planner).__module__.startswith("fbnt_ompl"):
        planner.clearQuery()
    else:
        planner.clear()


def plan_query(ss: og.SimpleSetup, start, goal, time_limit: float) -> dict:
    """Solve one query with the planner already set on ``ss``; the record of the CLI contract (no verdict yet).

    The planner keeps what it built (a roadmap) across calls; only the query is cleared. A planner with a
    ``time_limit`` attribute (:class:`~fbnt_ompl.ompl.planners.fmm.FMMPlanner`) has it set to ``time_limit``. Returns
    ``start``, ``goal``, ``status`` (the ``ob.PlannerStatus`` number, :data:`~fbnt_ompl.ompl.planners.base.STATUSES`;
    ``ob.PlannerStatus.CRASH`` when the solve raised), ``time_s`` (the whole solve, smoothing included, seconds; the
    set-up of the first query before it is not counted) and ``path``.
    """
    planner = ss.getPlanner()
    if hasattr(planner, "time_limit"):  # planners that budget their own work (FMMPlanner) get the limit
        planner.time_limit = float(time_limit)
    reset_query(planner)
    ss.getProblemDefinition().clearSolutionPaths()
    space = ss.getStateSpace()
    s, g = to_state(space, start), to_state(space, goal)
    ss.setStartAndGoalStates(s, g)
    # the one-time set-up (a field planner's warm-up loads or, on a fresh install, compiles its kernels) before the
    # clock starts, as ompl.tools.Benchmark sets its planners up before it times them; a no-op once done
    ss.setup()
    t0 = time.perf_counter()
    try:
        # a condition that reads the clock when asked: ss.solve(seconds) from 1 s on gives the planner one that a
        # thread evaluates every millisecond, and joining that thread costs about a millisecond per solve
        status = int(ss.solve(ob.timedPlannerTerminationCondition(float(time_limit))).getStatus())
        path = None
        if status in (ob.PlannerStatus.EXACT_SOLUTION, ob.PlannerStatus.APPROXIMATE_SOLUTION):
            path = path_to_array(ss.getSolutionPath(), len(start))
    except Exception as exc:  # a planner bug must not lose the other queries
        log.error("planner %s crashed: %s", planner.getName(), exc)
        status, path = int(ob.PlannerStatus.CRASH), None
    elapsed = time.perf_counter() - t0
    return {
        "start": [float(v) for v in start],
        "goal": [float(v) for v in goal],
        "status": status,
        "time_s": float(elapsed),
        "path": np.zeros((0, len(start))) if path is None else path,
    }
