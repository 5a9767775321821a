"""What the project's Python planners share: OMPL's never-throw ``solve``, the query's states, their settings.

OMPL planners report failures as status codes; an exception escaping ``solve`` would abort an
``ompl.tools.Benchmark``. :class:`PythonPlanner` turns one into ``CRASH`` (logged), hands the
subclass's ``_solve`` the query as numpy points, and lists its settings. Declared OMPL parameters
cannot be added from Python in the 1.7.0 wheel (``Planner.params()`` returns a copy), so the benchmark
runner writes :meth:`PythonPlanner.settings` into each log's planner block instead, where OMPL would
write the declared parameters (the Planner Arena database's ``plannerConfigs``).
"""

from __future__ import annotations

import logging
import time
from typing import Optional

import numpy as np

from fbnt_ompl.ompl import ob, ou
from fbnt_ompl.ompl.setup import array_to_path, own_motion_validator, path_to_array, state_to_array

log = logging.getLogger(__name__)

STATUSES = (("unknown", "Unknown status"), ("invalid_start", "Invalid start"), ("invalid_goal", "Invalid goal"),
            ("unrecognized_goal", "Unrecognized goal type"), ("timeout", "Timeout"),
            ("approximate", "Approximate solution"), ("exact", "Exact solution"), ("crash", "Crash"),
            ("abort", "Abort"), ("infeasible", "Infeasible"))
"""``ob.PlannerStatus`` by number: ``(the CLI's name, the benchmark log's description)``."""


def status_name(status) -> str:
    """The CLI's lower-case name of an ``ob.PlannerStatus``, of the status a solve returned, or of its number
    (:data:`STATUSES`; ``unknown`` for a number outside them)."""
    code = getattr(status, "getStatus", None)
    number = int(code() if callable(code) else status)
    return STATUSES[number][0] if 0 <= number < len(STATUSES) else "unknown"


def ompl_settings(planner: ob.Planner) -> dict[str, str]:
    """The declared parameters of an OMPL (C++) planner, ``{name: value}``."""
    values = ou.mapStringToString()
    planner.params().getParams(values)
    return {item.key(): item.data() for item in values}


class PythonPlanner(ob.Planner):
    """Base of the FBNT and FMM planners: subclasses implement ``_solve(ptc)`` and name their settings."""

    SETTINGS: tuple[str, ...] = ()
    """Attributes logged as the planner's configuration (:meth:`settings`)."""

    def __init__(self, si: ob.SpaceInformation, name: str):
        super().__init__(si, name)
        self._si = si
        self.dim = si.getStateDimension()
        """Dimension of the state space (2 or 3)."""
        self._motion = own_motion_validator(si)
        """``si``'s :class:`~fbnt_ompl.ompl.setup.DiscMotionValidator` when it is the project's (one vectorised check
        of a whole path), else None (OMPL's check, motion by motion); found again in :meth:`setup`."""
        self.path_refiner = None
        """The :class:`~fbnt_ompl.descent.refine.PathRefiner` applied to each exact solution (``+refine``), or None."""
        self.refine_stats: dict = {}
        """The last refinement: seconds it took and whether it replaced the path (written into the run's
        properties as ``refine_s`` and ``refined``)."""

    def refine_with(self, refiner) -> "PythonPlanner":
        """Refine every exact solution with ``refiner`` (a :class:`~fbnt_ompl.descent.refine.PathRefiner`) inside
        ``solve``; returns the planner."""
        self.path_refiner = refiner
        return self

    def setup(self) -> None:  # noqa: D102 (OMPL API)
        super().setup()
        self._motion = own_motion_validator(self._si)  # again here: the motion validator may have been replaced

    def path_is_valid(self, points: np.ndarray) -> bool:
        """Whether every motion of the polyline ``points [n, d]`` (metres) passes ``si``'s checks."""
        if self._motion is not None:
            return self._motion.check_polyline(points)
        return array_to_path(self._si, points).check()

    def solve(self, ptc) -> ob.PlannerStatus:  # noqa: D102 (OMPL API)
        self.refine_stats = {}
        try:
            status = self._solve(ptc)
            if self.path_refiner is not None and status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION:
                self._refine_solution()
            return status
        except Exception as exc:  # OMPL convention: log and return a status, never throw
            log.exception("%s planner crashed: %s", self.getName(), exc)
            return ob.PlannerStatus(ob.PlannerStatus.CRASH)

    def _refine_solution(self) -> None:
        """Replace the problem's solution path by :attr:`path_refiner`'s refinement of it where that is faster and
        passes the motion checks (:meth:`~fbnt_ompl.descent.refine.PathRefiner.refine` never makes it slower)."""
        t0 = time.perf_counter()
        pdef = self.getProblemDefinition()
        found = path_to_array(pdef.getSolutionPath(), self.dim)
        refined = self.path_refiner.refine(found, self.path_is_valid)
        if refined is not found:
            pdef.clearSolutionPaths()
            pdef.addSolutionPath(array_to_path(self._si, refined))
        self.refine_stats = {"refine_s": round(time.perf_counter() - t0, 6), "refined": int(refined is not found)}

    def _solve(self, ptc) -> ob.PlannerStatus:
        raise NotImplementedError

    def settings(self) -> dict[str, str]:
        """``{name: value}`` of :data:`SETTINGS` (what the benchmark logs record for this planner), and with
        ``+refine`` the refiner's settings (``refine_spacing``, ``refine_iterations``, ``refine_stages``,
        ``refine_limit``: metres, iterations, the band's stages as ``spacing multiple x iterations`` coarse to fine,
        the clearance it keeps in metres)."""
        out = {}
        for name in self.SETTINGS:
            v = getattr(self, name)
            v = getattr(v, "margin", v)  # a guard object is logged as its margin
            out[name] = str(int(v) if isinstance(v, bool) else v)
        if self.path_refiner is not None:
            r = self.path_refiner
            out.update(refine_spacing=f"{r.spacing:g}", refine_iterations=str(r.iterations),
                       refine_stages=" ".join(f"{m:g}x{i}" for m, i in r.stages) or "none",
                       refine_limit=f"{r.limit:g}")
        return out

    def clear(self) -> None:  # noqa: D102 (OMPL API)
        super().clear()
        self.refine_stats = {}

    def getPlannerData(self, data) -> None:  # noqa: N802, D102 (OMPL API)
        super().getPlannerData(data)
        self.add_properties(data, self.refine_stats)

    @staticmethod
    def add_properties(data, stats: dict) -> None:
        """Write ``stats`` (ints and floats) into ``data.properties`` with OMPL's type suffixes."""
        for k, v in stats.items():
            data.properties[f"{k} {'REAL' if isinstance(v, float) else 'INTEGER'}"] = str(v)

    def query(self) -> tuple[Optional[np.ndarray], Optional[np.ndarray]]:
        """The query's start and goal ``[d]`` in metres: the next start of the planner's input states and the
        goal's state (or a sample of a goal region); ``(None, None)`` when there is no start."""
        st = self.getPlannerInputStates().nextStart()
        if st is None:
            return None, None
        goal_obj = self.getProblemDefinition().getGoal()
        if hasattr(goal_obj, "getState"):
            goal = state_to_array(goal_obj.getState(), self.dim)
        else:
            gs = self._si.allocState()
            goal_obj.sampleGoal(gs)
            goal = state_to_array(gs, self.dim)
        return state_to_array(st, self.dim), goal

    def checked_query(self) -> tuple[Optional[ob.PlannerStatus], Optional[np.ndarray], Optional[np.ndarray]]:
        """``(status, start, goal)``: the INVALID_START / INVALID_GOAL status of a query that cannot be planned
        (:meth:`invalid_query`, or no start among the input states) and no points, else ``(None, start, goal)``."""
        invalid = self.invalid_query()
        if invalid is not None:
            return invalid, None, None
        start, goal = self.query()
        if start is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START), None, None
        return None, start, goal

    def invalid_query(self) -> Optional[ob.PlannerStatus]:
        """``INVALID_START`` when no start state is valid, ``INVALID_GOAL`` when the goal state is invalid, else None.

        Checked before planning, because OMPL's planners disagree here: BIT* reports TIMEOUT for both, RRT* an
        approximate solution for an invalid goal, and most wait out the time limit for a valid goal. Goals
        that are regions (no single state) are left to the planner.
        """
        si, pdef = self._si, self.getProblemDefinition()
        starts = [pdef.getStartState(i) for i in range(pdef.getStartStateCount())]
        if not any(si.satisfiesBounds(s) and si.isValid(s) for s in starts):
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        goal = pdef.getGoal()
        if hasattr(goal, "getState"):
            state = goal.getState()
            if not (si.satisfiesBounds(state) and si.isValid(state)):
                return ob.PlannerStatus(ob.PlannerStatus.INVALID_GOAL)
        return None
