"""FB-NTFields as a drop-in OMPL planner (``ss.setPlanner(FBNTPlanner(si, model))``).

``solve`` reads the start and the goal from the problem definition, runs the bidirectional
descent of the learned time field (paper eq. 9: ``q <- q - gamma S^2(q) grad_q T`` for start and
goal together), joins the two halves and hands OMPL a ``PathGeometric``. The path is reported as an
exact solution only when every motion passes the space information's checks; otherwise the longest
valid prefix is an approximate solution, or, with ``repair`` on, each invalid stretch is replanned by
RRTConnect and the planner data says it repaired. Given the ``world``, the descent keeps its points
``guard`` metres clear of obstacles (:class:`~fbnt_ompl.descent.descent.ClearanceGuard`).
"""

from __future__ import annotations

import dataclasses
import logging
import os
import time
from typing import Optional, TYPE_CHECKING, Union

import numpy as np

from fbnt_ompl.ompl import ob, og
from fbnt_ompl.descent.descent import ClearanceGuard
from fbnt_ompl.descent.options import DESCENT_SETTINGS, DescentOptions
from fbnt_ompl.descent.refine import PathRefiner
from fbnt_ompl.descent.subgoals import SubgoalGraph, build_graph, descend_or_chain, field_graph
from fbnt_ompl.ompl.setup import array_to_path, path_to_array, to_state
from fbnt_ompl.core.paths import rdp
from fbnt_ompl.ompl.planners.base import PythonPlanner
from fbnt_ompl.ompl.registry import PLANNER_NAMES

if TYPE_CHECKING:  # the torch module; planning runs on its compiled twin without torch
    from fbnt_ompl.field.fbnt import TimeField

log = logging.getLogger(__name__)


def load_model(model: Union[TimeField, str, os.PathLike], world=None, robot_radius=None, force: bool = False,
               method: Optional[str] = None) -> TimeField:
    """A trained field from an object or a checkpoint path (checked against ``world`` and ``robot_radius``, and
    with ``method`` against its representation: ValueError for an object, InputError for a checkpoint). A checkpoint
    of an fbnt field loads as a :class:`~fbnt_ompl.field.frozen.FrozenField` (numpy weights and the compiled twin:
    no torch)."""
    if isinstance(model, (str, os.PathLike)):
        from fbnt_ompl.field.checkpoint import load_inference_field

        return load_inference_field(model, world=world, robot_radius=robot_radius, force=force, method=method)
    if method is not None and getattr(model, "method", None) != method:
        raise ValueError(f"the {method} planner needs a {method} field, not a {getattr(model, 'method', '?')} one")
    return model


def invalid_stretches(si: ob.SpaceInformation, points: np.ndarray, motion=None) -> list[tuple[int, int]]:
    """Index ranges ``(a, b)`` of waypoints to replace so that every motion passes the checks.

    ``points[0]`` must be a valid state (the query's start). ``motion``: the project's motion validator of
    ``si`` (:func:`~fbnt_ompl.ompl.setup.own_motion_validator`), which checks the whole polyline in one call
    first. Each motion is checked with ``si.checkMotion``, which also checks its end state, so waypoint states are only queried one by one
    around a failing motion. Each range covers a run of failing motions, widened until both
    ``points[a]`` and ``points[b]`` are valid states; overlapping ranges are merged. Empty when the path
    is valid; ``[(-1, -1)]`` when a failing run reaches an invalid last waypoint (nothing to repair from).
    """
    if motion is not None and motion.check_polyline(points):
        return []  # the common case, in one vectorised call; the motions are checked one by one only on failure
    space = si.getStateSpace()
    states = [to_state(space, q) for q in points]
    ok_motion = [si.checkMotion(states[i](), states[i + 1]()) for i in range(len(points) - 1)]
    if all(ok_motion):
        return []
    ok_state = {}

    def valid(i: int) -> bool:
        if i not in ok_state:
            ok_state[i] = i == 0 or si.isValid(states[i]())
        return ok_state[i]

    out: list[tuple[int, int]] = []
    for i, ok in enumerate(ok_motion):
        if ok:
            continue
        a, b = i, i + 1
        while a > 0 and not valid(a):
            a -= 1
        while b < len(points) - 1 and not valid(b):
            b += 1
        if not (valid(a) and valid(b)):
            return [(-1, -1)]
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(b, out[-1][1]))
        else:
            out.append((a, b))
    return out


class FBNTPlanner(PythonPlanner):
    """Learned FB-NTFields planner for a ``SpaceInformation`` over a real vector space in metres.

    Settings: its own, ``repair`` (replan invalid stretches with RRTConnect) and ``simplify_tolerance`` (metres:
    waypoints within it of the line through their neighbours are dropped before the checks; 0 keeps all), and the
    descent's, the fields of :class:`~fbnt_ompl.descent.options.DescentOptions` (``options``, or each by name as a
    keyword: ``step``, ``tolerance``, ``max_steps``, ``stride``, ``guard``, ``fallback``, ``follow``, ``subgoals``,
    ``refine``).
    The guard, the subgoal chains and the refinement need ``world`` (its distance grid and TSDF speed) and are off
    without it; the subgoal graph comes from the checkpoint or is built in ``setup``.
    """

    SETTINGS = ("method", "repair", "simplify_tolerance") + DESCENT_SETTINGS

    def __init__(self, si: ob.SpaceInformation, model: Union[TimeField, str, os.PathLike], world=None,
                 robot_radius: Optional[float] = None, force: bool = False, repair: bool = False,
                 simplify_tolerance: float = 0.01, method: str = "fbnt", options: Optional[DescentOptions] = None,
                 **descent):
        unknown = sorted(set(descent) - set(DESCENT_SETTINGS))
        if unknown:
            raise TypeError(f"FBNTPlanner: unknown settings {unknown}")
        opts = dataclasses.replace(options or DescentOptions(), **descent)
        step, tolerance, max_steps, guard = opts.step, opts.tolerance, opts.max_steps, opts.guard
        if method not in PLANNER_NAMES:
            raise ValueError(f"method {method!r}: expected one of {', '.join(PLANNER_NAMES)}")
        super().__init__(si, PLANNER_NAMES[method])
        self.method = method
        """The field representation this planner descends (``fbnt``, ``ntfields``, ``pntfields``; the model's)."""
        self.model = load_model(model, world, robot_radius, force, method=method)
        """The trained field: a :class:`~fbnt_ompl.field.fbnt.TimeField` (fbnt; a
        :class:`~fbnt_ompl.field.frozen.FrozenField` when loaded from a checkpoint) or a
        :class:`~fbnt_ompl.field.single.SingleNetField` (ntfields, pntfields)."""
        self.fast = self.model.twin()
        """Its inference twin, used for every descent step (same values; compiled for fbnt)."""
        if self.model.dim != self.dim:
            raise ValueError(f"model is {self.model.dim}D but the state space is {self.dim}D")
        self.step = float(step)
        """gamma of eq. 9: metres moved per descent step at unit speed."""
        self.tolerance = float(tolerance) if tolerance is not None else 2 * self.step
        """The halves join when start and goal fronts are closer than this (metres)."""
        self.max_steps = int(max_steps)
        """Descent step budget per query."""
        self.repair = bool(repair)
        """Replan motions that fail the checks with RRTConnect instead of reporting failure."""
        self.simplify_tolerance = float(simplify_tolerance)
        """Ramer-Douglas-Peucker tolerance in metres applied to the descent path (0: off)."""
        self.stride = float(opts.stride)
        """Most times eq. 9's move that a descent step takes where the clearance allows (with the guard)."""
        self.guard = ClearanceGuard.from_world(world, self.model.cfg.robot_radius, guard, stride=self.stride) \
            if world is not None and guard is not None else None
        """The :class:`~fbnt_ompl.descent.descent.ClearanceGuard` of the descent, or None."""
        self.fallback = bool(opts.fallback)
        """Retry a stalled descent one-sided (start only, then goal only) before giving up."""
        self.follow = int(opts.follow)
        """Rounds of boundary following (Bug-style) for descents still stalled against an obstacle (0 = off)."""
        self.world = world
        self.subgoals = bool(opts.subgoals) and world is not None
        """Chain descents through the subgoal graph when the direct descent fails (needs ``world``)."""
        self.refine = bool(opts.refine) and world is not None
        """Refine found paths under the travel-time objective (needs ``world``)."""
        self.refiner = PathRefiner.from_world(world, self.model.cfg.robot_radius, self.model.cfg.speed,
                                              guard) \
            if world is not None else None
        """The :class:`~fbnt_ompl.descent.refine.PathRefiner` of ``world`` (None without one)."""
        self.graph: Optional[SubgoalGraph] = None
        """The field's :class:`~fbnt_ompl.descent.subgoals.SubgoalGraph` (from the checkpoint or built in ``setup``);
        edges that fail this planner's motion checks are dropped from it as queries use them, until ``clear``."""
        self._graph_built: Optional[SubgoalGraph] = None
        self._warmed = False
        self._checked: Optional[tuple] = None
        self.repair_smoothing_s = 0.05
        """Seconds of OMPL path simplification applied to a repaired path."""
        self.repaired = False
        """Whether the last solve repaired part of its path."""
        self.last_stats: dict = {}
        """Facts about the last solve (ints and floats): descent steps, converged, stretches repaired, seconds."""

    @property
    def options(self) -> DescentOptions:
        """This planner's descent settings as one :class:`~fbnt_ompl.descent.options.DescentOptions`."""
        return DescentOptions(step=self.step, tolerance=self.tolerance, max_steps=self.max_steps, stride=self.stride,
                              guard=self.guard.margin if self.guard is not None else None, fallback=self.fallback,
                              follow=self.follow, subgoals=self.subgoals, refine=self.refine)

    # --- OMPL API ------------------------------------------------------------------------------------
    def setup(self) -> None:  # noqa: D102
        super().setup()
        self._ensure_graph()
        self._warm_up()

    def _warm_up(self) -> None:
        """A few descent steps between two points of the map, so that the compiled code is loaded (or, on a
        fresh install, compiled: seconds) in ``setup`` and not inside the first timed solve."""
        if self._warmed:
            return
        self._warmed = True
        lo, hi = self.model.dec.box_lo.min(0), self.model.dec.box_hi.max(0)
        a, b = lo + 0.4 * (hi - lo), lo + 0.6 * (hi - lo)
        try:
            descend_or_chain(self.fast, self.world, self.model.cfg.robot_radius, self.guard, None, a[None], b[None],
                             dataclasses.replace(self.options, max_steps=3))
            if self.refiner is not None:
                self.refiner.warm_up(a, b)
            if self._motion is not None:  # the polyline check's kernel (and the map's distance grid it uses)
                self._motion.check_polyline(np.array([a, b]))
        except Exception as exc:  # noqa: BLE001 (setup must not throw; a real fault shows again in solve, as CRASH)
            log.debug("FBNT warm-up failed: %s", exc)

    def _ensure_graph(self) -> None:
        if self.subgoals and self._graph_built is None:
            self._graph_built = field_graph(self.model, self.world, self.guard, step=self.step) \
                if self.guard is not None else build_graph(self.fast, self.world, self.model.cfg.robot_radius, None,
                                                           step=self.step)
        if self.subgoals and self.graph is None:
            self.graph = self._graph_built.copy()

    def clear(self) -> None:  # noqa: D102
        super().clear()
        self.graph = None  # the next solve starts from the graph as built, with none of its edges dropped
        self.repaired = False
        self.last_stats = {}

    def clearQuery(self) -> None:  # noqa: N802
        """Forget the query, keep the subgoal graph with the edges checked or dropped so far. (OMPL's
        ``Planner::clearQuery`` calls ``clear()``, which would hand every query a fresh copy of the graph: its edges
        checked again and its adjacency rebuilt.)"""
        ob.Planner.clear(self)  # OMPL's Planner::clear itself: the planner's input states
        self.repaired = False

    def getPlannerData(self, data) -> None:  # noqa: N802, D102
        super().getPlannerData(data)
        data.properties["repaired BOOLEAN"] = "1" if self.repaired else "0"
        self.add_properties(data, self.last_stats)

    # --- work ----------------------------------------------------------------------------------------
    def _simplified(self, path: np.ndarray) -> np.ndarray:
        """The path with waypoints within :attr:`simplify_tolerance` of their neighbours' line dropped, where that
        keeps it valid (cutting a corner can touch an obstacle); else the path as it is."""
        if self.simplify_tolerance <= 0:
            return path
        short = rdp(path, self.simplify_tolerance)
        return short if len(short) == len(path) or self._valid(short) else path

    def _valid(self, path: np.ndarray) -> bool:
        """Whether every motion of ``path`` passes the checks: the polyline in one vectorised call, remembered for
        the last path checked; which stretches fail is worked out only for a path that is returned
        (:meth:`_stretches`)."""
        key = path.tobytes()
        if self._checked is None or self._checked[0] != key:
            if self._motion is None:
                return not self._stretches(path)
            self._checked = (key, [] if self._motion.check_polyline(path) else None)
        return self._checked[1] == []

    def _stretches(self, path: np.ndarray) -> list:
        """:func:`invalid_stretches` of ``path``, remembered for the last path checked (checked once per solve)."""
        key = path.tobytes()
        if self._checked is None or self._checked[0] != key or self._checked[1] is None:
            self._checked = (key, invalid_stretches(self._si, path, self._motion))
        return self._checked[1]

    def _solve(self, ptc) -> ob.PlannerStatus:
        t0 = time.perf_counter()
        self.repaired = False
        pdef = self.getProblemDefinition()
        invalid, start, goal = self.checked_query()
        if invalid is not None:
            return invalid
        self._ensure_graph()
        res = descend_or_chain(self.fast, self.world, self.model.cfg.robot_radius, self.guard,
                               self.graph if self.subgoals else None, start[None], goal[None], self.options,
                               should_stop=ptc, is_valid=lambda i, p: self._valid(self._simplified(p)),
                               is_clear=self.path_is_valid,
                               refiner=self.refiner)
        path = self._simplified(res.paths[0])
        converged = bool(res.converged[0])
        self.last_stats = {"descent_steps": int(res.steps[0]), "converged": int(converged),
                           "descent_mode": int(res.mode[0]), "refined": int(res.refined[0])}
        if ptc() and not converged:
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        stretches = self._stretches(path)
        if stretches and self.repair and stretches != [(-1, -1)]:
            fixed = self._repair(path, stretches, ptc)
            if fixed is not None:
                path, self.repaired = fixed, True
                stretches = []
        self.last_stats.update(repaired=int(self.repaired), solve_s=round(time.perf_counter() - t0, 6))
        if not stretches:
            pdef.addSolutionPath(array_to_path(self._si, path))
            return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)
        # the longest valid prefix from the start is the best partial path
        end = stretches[0][0] if stretches[0][0] >= 0 else 0
        prefix = path[: end + 1]
        if ptc():
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        pdef.addSolutionPath(array_to_path(self._si, prefix), True, float(np.linalg.norm(prefix[-1] - goal)),
                             self.getName())
        return ob.PlannerStatus(ob.PlannerStatus.APPROXIMATE_SOLUTION)

    def _repair(self, path: np.ndarray, stretches: list[tuple[int, int]], ptc) -> Optional[np.ndarray]:
        """Replace each invalid stretch ``path[a..b]`` by an RRTConnect path between its valid ends."""
        pieces, last = [], 0
        space = self._si.getStateSpace()
        for a, b in stretches:
            pdef = ob.ProblemDefinition(self._si)
            sa, sb = to_state(space, path[a]), to_state(space, path[b])
            pdef.setStartAndGoalStates(sa, sb)
            rrt = og.RRTConnect(self._si)
            rrt.setProblemDefinition(pdef)
            rrt.setup()
            status = rrt.solve(ptc)
            if status.getStatus() != ob.PlannerStatus.EXACT_SOLUTION:
                log.info("FBNT repair of waypoints %d-%d failed (%s)", a, b, status)
                return None
            sub = pdef.getSolutionPath()
            og.PathSimplifier(self._si).simplifyMax(sub)
            pieces += [path[last:a], path_to_array(sub, self.dim)]
            last = b + 1
        pieces.append(path[last:])
        self.last_stats["stretches_repaired"] = len(stretches)
        # the kept field stretches of a failed descent can wander: shortcut the joined path (validity is kept)
        joined = array_to_path(self._si, np.vstack([p for p in pieces if len(p)]))
        og.PathSimplifier(self._si).simplify(joined, self.repair_smoothing_s)
        return path_to_array(joined, self.dim)
