"""OMPL objectives for sampling planners (BIT*, AIT*, EIT*, LazyPRM*): path length, or travel time under the
field's speed model, each with the Euclidean bound or the learned cost-to-go as heuristic.

:class:`TravelTimeObjective` is the objective the learned T estimates the cost-to-go of: the motion cost
is the integral of ds / S*(q) (the TSDF speed of training, slow near walls), so T(q, goal) is its
cost-to-go; its heuristics are the Euclidean bounds. :class:`LearnedTravelTimeObjective` adds the learned
T, and its heuristics never exceed what they bound: the motion heuristic is
``max(Euclidean / S_max, min(scale T(a, b), motion cost of a -> b))`` and the cost-to-go
``max(Euclidean / S_max, scale T(q, goal))`` with the goal's embedding cached.

Every objective here is a Python subclass of an OMPL class, and OMPL then looks for a Python override on each of
its virtual calls (cost arithmetic included); the Euclidean length objective is therefore OMPL's own, made in C++
(:func:`path_length_objective`).

:class:`FBNTCostToGo` is a path-length objective whose ``motionCostHeuristic(a, b)`` is
``scale * T(a, b)`` (``form="time"``, eq. 6) or its hard-max metric form (``form="metric"``, the
default, see :attr:`FBNTCostToGo.form`), and whose cost-to-go heuristic is the same towards the goal. The learned T is a
travel time under a speed of at most 1 m per time unit, so it tends to *over*-estimate the path
length near obstacles; a ``scale`` below 1 (a fixed factor, or :func:`calibrate_scale` on held-out
pairs) pulls it back towards admissibility. Trade-off: a larger scale focuses the search harder
(faster first solutions), an inadmissible one may make asymptotically optimal planners settle on a
worse path or prune good ones.

In ompl 1.7.0 ``OptimizationObjective.costToGo`` is not virtual from Python, so the cost-to-go is
given through ``setCostToGoHeuristic``. Embeddings are cached per state (the goal's included), so a
call on states seen before costs a few vector operations.
"""

from __future__ import annotations

import logging
import math
from typing import Optional, TYPE_CHECKING

import numpy as np

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.ompl import ob, og
from fbnt_ompl.ompl.registry import LEARNED_HEURISTIC_PLANNERS, LEARNED_HEURISTICS, OBJECTIVES
from fbnt_ompl.field.config import SpeedConfig
from fbnt_ompl.field.kernels.fbnt import time_pair
from fbnt_ompl.field.speed import TravelTime, max_speed, target_speed
from fbnt_ompl.ompl.setup import state_to_array

if TYPE_CHECKING:  # the torch module; planning runs on its compiled twin without torch
    from fbnt_ompl.field.fbnt import TimeField

log = logging.getLogger(__name__)


class EmbeddingCache:
    """Embeddings ``[k]`` of single points, cached by their coordinates (sampling planners revisit their samples);
    emptied when it holds ``size`` of them."""

    def __init__(self, model: TimeField, size: int = 200_000):
        if getattr(model, "method", "fbnt") != "fbnt":
            raise ValueError(f"the learned heuristic uses FB-NTFields' embedding; a {model.method} field has none")
        self.fast = model.fast
        """Compiled evaluation of the field."""
        self.size = size
        self._cache: dict[bytes, np.ndarray] = {}

    def __call__(self, q: np.ndarray) -> np.ndarray:
        key = q.tobytes()
        e = self._cache.get(key)
        if e is None:
            if len(self._cache) >= self.size:
                self._cache.clear()
            e = self._cache[key] = self.fast.embed_np(q[None])[0][0]
        return e


def metric_form(model: TimeField, ea: np.ndarray, eb: np.ndarray) -> np.ndarray:
    """``alpha beta max_i |Phi_i(a) - Phi_i(b)|`` for embeddings ``[..., k]`` -> ``[...]``: the hard maximum that
    eq. 6's logsumexp smooths (at least T, at most ``alpha log k`` above it; a true metric); with
    ``ModelConfig.groups`` G the mean over the groups' maxima."""
    m = model.cfg.model
    diff = np.abs(np.asarray(ea) - np.asarray(eb))  # [..., k]
    diff = diff.reshape(*diff.shape[:-1], m.groups, diff.shape[-1] // m.groups)  # [..., G, k / G]
    return m.alpha * m.beta * diff.max(-1).mean(-1)


class _HeuristicObjective(ob.PathLengthOptimizationObjective):
    """An objective whose two heuristics OMPL calls are numpy functions of points in metres: the motion heuristic
    :meth:`heuristic` (``motionCostHeuristic``) and the cost-to-go :meth:`cost_to_go` (``setCostToGoHeuristic``,
    since ``costToGo`` is not virtual in the 1.7.0 bindings); counts the calls."""

    def __init__(self, si: ob.SpaceInformation):
        super().__init__(si)
        self.dim = si.getStateDimension()
        self.calls = {"motion": 0, "cost_to_go": 0}
        """How often OMPL called each heuristic (for profiling and tests)."""
        self._heuristic = ob.CostToGoHeuristic(self._cost_to_go)  # keep a reference alive
        self.setCostToGoHeuristic(self._heuristic)

    def heuristic(self, a: np.ndarray, b: np.ndarray) -> float:
        raise NotImplementedError

    def cost_to_go(self, q: np.ndarray, goal: np.ndarray) -> float:
        raise NotImplementedError

    def motionCostHeuristic(self, s1, s2) -> ob.Cost:  # noqa: N802 (OMPL API)
        self.calls["motion"] += 1
        return ob.Cost(self.heuristic(state_to_array(s1, self.dim), state_to_array(s2, self.dim)))

    def _cost_to_go(self, state, goal) -> ob.Cost:
        self.calls["cost_to_go"] += 1
        g = _goal_point(goal, self.dim)
        if g is None:
            return ob.Cost(0.0)
        return ob.Cost(self.cost_to_go(state_to_array(state, self.dim), g))


class FBNTCostToGo(_HeuristicObjective):
    """Path length with the learned time field as motion-cost and cost-to-go heuristic."""

    def __init__(self, si: ob.SpaceInformation, model: TimeField, scale: float = 1.0, form: str = "metric"):
        super().__init__(si)
        if not scale > 0:
            raise ValueError(f"heuristic scale {scale}: expected a positive factor")
        if form not in ("metric", "time"):
            raise ValueError(f"heuristic form {form!r}: expected 'metric' or 'time'")
        self.model = model
        self._embed = EmbeddingCache(model)
        self.scale = float(scale)
        """Factor applied to the field (<= 1 moves the heuristic towards admissible)."""
        self.form = form
        """"time": ``T(a, b)`` itself (eq. 6). "metric": ``alpha beta max_i |Phi_i(a) - Phi_i(b)|``, the
        hard maximum that eq. 6's logsumexp smooths: at most ``alpha log k`` above T, and a true metric
        (triangle inequality). T itself breaks the triangle inequality on a few percent of triples, and
        BIT* in ompl 1.7.0 was seen to crash (segfault) with such a heuristic."""

    def time(self, a: np.ndarray, b: np.ndarray) -> float:
        """The heuristic between two points in metres (see :attr:`form` and :attr:`scale`)."""
        ea, eb = self._embed(a), self._embed(b)
        if self.form == "time":
            return self.scale * float(self.model.time_from_embeddings_np(ea, eb))
        return self.scale * float(metric_form(self.model, ea, eb))

    def heuristic(self, a: np.ndarray, b: np.ndarray) -> float:
        return self.time(a, b)

    def cost_to_go(self, q: np.ndarray, goal: np.ndarray) -> float:
        return self.time(q, goal)


BOUND_SHRINK = 1.0 - 1e-9
"""Factor on the Euclidean bounds of the objectives whose motion cost is computed otherwise (the travel-time
integral, a cost in Python): in free space cost and bound are equal up to rounding, and BIT* in 1.7.0 prunes a
vertex of its own best path (and then follows its null parent: a segfault, see :data:`LEARNED_BITSTAR_PRUNING`)
when rounding puts the bound a few ulps above the cost."""


class _TravelTime:
    """The travel-time motion cost, shared by :class:`TravelTimeObjective` and :class:`LearnedTravelTimeObjective`."""

    def _set_speed(self, si: ob.SpaceInformation, world, robot_radius: float, speed: SpeedConfig) -> None:
        self.dim = si.getStateDimension()
        self.world = world
        self.robot_radius = float(robot_radius)
        self.speed = speed
        """The speed model (the field's own when a model is given)."""
        self.travel = TravelTime.of(world, robot_radius, speed)
        """The travel-time integral (its ``step``: the validator's resolution)."""
        self.step = self.travel.step
        """Integration step in metres (the validator's resolution)."""
        self.s_max = max_speed(speed)
        """Largest speed (m/s, at most 1): ``|b - a| / s_max`` bounds every motion's time from below."""
        self.motion_cost(world.lo, world.lo)  # loads the compiled kernel now, not inside the first solve

    def motion_cost(self, a: np.ndarray, b: np.ndarray, cap: float = math.inf) -> float:
        """Seconds of the straight motion ``a -> b``, or ``cap`` once it reaches it
        (:class:`~fbnt_ompl.field.speed.TravelTime`, compiled)."""
        return float(self.travel.segments(np.asarray(a, float)[None], np.asarray(b, float)[None],
                                          np.array([cap]))[0])

    def motionCost(self, s1, s2) -> ob.Cost:  # noqa: N802 (OMPL API)
        return ob.Cost(self.motion_cost(state_to_array(s1, self.dim), state_to_array(s2, self.dim)))


class TravelTimeObjective(_TravelTime, ob.PathLengthOptimizationObjective):
    """Travel time under the TSDF speed S* (seconds; clearance-aware cost) with the Euclidean bound.

    The motion heuristic ``|b - a| / S_max`` is one call of OMPL's distance (the planner that calls it most, AIT*,
    makes hundreds of thousands of calls in 5 s on an office floor); the cost-to-go is OMPL's own (C++) distance to
    the goal, which S* <= 1 m/s makes a lower bound as well (equal to ``|q - goal| / S_max`` at the default speed,
    whose S_max is 1). Subclasses the path-length objective so informed samplers stay correct: a path
    whose time is at most c is at most c metres long, and the length-informed set contains the time-informed one.
    """

    def __init__(self, si: ob.SpaceInformation, world, robot_radius: float, speed: SpeedConfig | None = None):
        ob.PathLengthOptimizationObjective.__init__(self, si)
        self._set_speed(si, world, robot_radius, speed or SpeedConfig())
        self._distance = si.distance
        self._inv_s_max = BOUND_SHRINK / self.s_max
        self.model = None
        """No learned field (see :class:`LearnedTravelTimeObjective`)."""

    def motion_heuristic(self, a: np.ndarray, b: np.ndarray) -> float:
        """The lower bound on the time of ``a -> b``: ``|b - a| / S_max`` (never above :meth:`motion_cost`; times
        :data:`BOUND_SHRINK`)."""
        return float(np.linalg.norm(b - a)) * self._inv_s_max

    def motionCostHeuristic(self, s1, s2) -> ob.Cost:  # noqa: N802 (OMPL API)
        return ob.Cost(self._distance(s1, s2) * self._inv_s_max)  # one C++ call: AIT* makes ~10^5 a second


class LearnedTravelTimeObjective(_TravelTime, _HeuristicObjective):
    """Travel time under the field's TSDF speed S* (seconds) with the learned T tightening the Euclidean bound."""

    def __init__(self, si: ob.SpaceInformation, world, robot_radius: float, model: TimeField, scale: float = 1.0):
        _HeuristicObjective.__init__(self, si)
        if not scale > 0:
            raise ValueError(f"heuristic scale {scale}: expected a positive factor")
        self._set_speed(si, world, robot_radius, model.cfg.speed)
        self.model = model
        self.scale = float(scale)
        """Factor on the learned T (<= 1 moves it towards admissible)."""
        self._embed = EmbeddingCache(model)

    def learned(self, a: np.ndarray, b: np.ndarray) -> float:
        """``scale * T(a, b)`` (eq. 6) with cached embeddings."""
        m = self.model.cfg.model
        return self.scale * time_pair(self._embed(a), self._embed(b), m.alpha, m.beta, m.groups)

    def motion_heuristic(self, a: np.ndarray, b: np.ndarray) -> float:
        """A lower bound on the time of ``a -> b``: ``max(|b - a| / S_max, min(scale T, motion cost))``, never above
        :meth:`motion_cost`."""
        euclid = float(np.linalg.norm(b - a)) / self.s_max
        t = self.learned(a, b)
        return euclid if t <= euclid else self.motion_cost(a, b, cap=t)  # min(T, motion cost), stopped at T

    def heuristic(self, a: np.ndarray, b: np.ndarray) -> float:
        return self.motion_heuristic(a, b)

    def cost_to_go(self, q: np.ndarray, goal: np.ndarray) -> float:
        """``max(|q - goal| / S_max, scale T(q, goal))``."""
        return max(float(np.linalg.norm(goal - q)) / self.s_max, self.learned(q, goal))


class _LearnedEstimate:
    """``motionCostBestEstimate(a, b)`` = the learned ``T(a, b)`` (eq. 6, cached embeddings): an estimate that may
    exceed the cost, which EIT* orders its search by while it prunes with the admissible ``motionCostHeuristic``
    (OMPL's objective keeps the two apart)."""

    def _set_estimate(self, si: ob.SpaceInformation, model: TimeField) -> None:
        self.dim = si.getStateDimension()
        self.model = model
        self._embed = EmbeddingCache(model)
        self.estimates = 0
        """How often OMPL asked for the best estimate."""

    def estimate(self, a: np.ndarray, b: np.ndarray) -> float:
        """The learned ``T(a, b)`` in seconds (metres at the free-space speed of 1)."""
        m = self.model.cfg.model
        return float(time_pair(self._embed(a), self._embed(b), m.alpha, m.beta, m.groups))

    def motionCostBestEstimate(self, s1, s2) -> ob.Cost:  # noqa: N802 (OMPL API)
        self.estimates += 1
        return ob.Cost(self.estimate(state_to_array(s1, self.dim), state_to_array(s2, self.dim)))


class EstimateTravelTimeObjective(_LearnedEstimate, TravelTimeObjective):
    """:class:`TravelTimeObjective` (Euclidean bounds) with the learned T as the best estimate of a motion's time."""

    def __init__(self, si: ob.SpaceInformation, world, robot_radius: float, model: TimeField):
        TravelTimeObjective.__init__(self, si, world, robot_radius, model.cfg.speed)
        self._set_estimate(si, model)


class EstimateLengthObjective(_LearnedEstimate, ob.PathLengthOptimizationObjective):
    """Path length (Euclidean bounds) with the learned T as the best estimate of a motion's length (T is a time at
    a free-space speed of 1 m/s: metres where the motion keeps clear of walls)."""

    def __init__(self, si: ob.SpaceInformation, model: TimeField):
        ob.PathLengthOptimizationObjective.__init__(self, si)
        self._set_estimate(si, model)


class _Seedable:
    """An objective on OMPL's base class, whose informed sampler (``RejectionInfSampler``) draws from the state
    space's sampler, so that a seeded sampler (:mod:`fbnt_ompl.ompl.seeding`) reaches BIT*, AIT* and EIT*. The
    Euclidean bound is the motion heuristic and OMPL's distance to the goal region the cost-to-go."""

    def _set_bounds(self, si: ob.SpaceInformation, inv_speed: float) -> None:
        self._distance = si.distance
        self._inv_s_max = BOUND_SHRINK * float(inv_speed)
        self._cost_to_go_fn = ob.CostToGoHeuristic(self._goal_bound)  # keep a reference alive
        self.setCostToGoHeuristic(self._cost_to_go_fn)

    def _goal_bound(self, state, goal) -> ob.Cost:
        return ob.Cost(max(goal.distanceGoal(state), 0.0) * self._inv_s_max)

    def stateCost(self, s) -> ob.Cost:  # noqa: N802 (OMPL API)
        return self.identityCost()

    def motionCostHeuristic(self, s1, s2) -> ob.Cost:  # noqa: N802 (OMPL API)
        return ob.Cost(self._distance(s1, s2) * self._inv_s_max)


class SeedableTravelTimeObjective(_Seedable, _TravelTime, ob.OptimizationObjective):
    """:class:`TravelTimeObjective`'s costs and bounds on OMPL's base objective (see :class:`_Seedable`)."""

    def __init__(self, si: ob.SpaceInformation, world, robot_radius: float, speed: SpeedConfig | None = None):
        ob.OptimizationObjective.__init__(self, si)
        self._set_speed(si, world, robot_radius, speed or SpeedConfig())
        self._set_bounds(si, 1.0 / self.s_max)
        self.model = None


class SeedableLengthObjective(_Seedable, ob.OptimizationObjective):
    """Path length and its Euclidean bounds on OMPL's base objective (see :class:`_Seedable`)."""

    def __init__(self, si: ob.SpaceInformation):
        ob.OptimizationObjective.__init__(self, si)
        self._set_bounds(si, 1.0)

    def motionCost(self, s1, s2) -> ob.Cost:  # noqa: N802 (OMPL API)
        return ob.Cost(self._distance(s1, s2))


def _goal_point(goal, dim: int) -> Optional[np.ndarray]:
    """The goal state of a ``GoalState`` (None for other goal types)."""
    try:
        return state_to_array(goal.getState(), dim)
    except AttributeError:
        return None


def calibrate_scale(model: TimeField, world, robot_radius: float, n_goals: int = 4, n_per_goal: int = 50,
                    quantile: float = 0.05, seed: int = 0, objective: str = "length", collision=None) -> float:
    """A scale so that ``scale * h <= optimal cost`` on all but ``quantile`` of held-out pairs, where ``h`` is the
    learned heuristic of the objective: T for ``time`` (:class:`TravelTimeObjective`), the metric form
    ``alpha beta max_i |Phi_i(a) - Phi_i(b)|`` of :class:`FBNTCostToGo` for ``length`` (it is at least T).

    Optimal costs come from fast marching on the robot's free cells: at unit speed for the ``length``
    objective, at the field's TSDF speed for ``time``. ``collision``: the scene's FCL model (built when None).
    """
    from fbnt_ompl.core.collision import CollisionModel
    from fbnt_ompl.core.geodesic import arrival_times, read_times
    from fbnt_ompl.core.queries import sample_free_points

    rng = np.random.default_rng(seed)
    grid = world.planning_grid(robot_radius)
    collision, labels = collision or CollisionModel(world, robot_radius), grid.components(robot_radius)
    speed = None if objective == "length" else (lambda sd: target_speed(sd, robot_radius, model.cfg.speed))
    ratios = []
    for _ in range(n_goals):
        (goal,), _ = sample_free_points(world, robot_radius, 1, rng, collision, labels)
        grid, geo = arrival_times(world, robot_radius, goal, speed)
        pts, _ = sample_free_points(world, robot_radius, n_per_goal, rng, collision, labels)
        d = read_times(grid, geo, pts)
        if objective == "length":  # the metric form FBNTCostToGo uses
            t = metric_form(model, model.embed_np(pts)[0], model.embed_np(goal[None])[0])  # [n, k] vs [1, k]
        else:
            t, _ = model.time_and_grad(pts, np.repeat(goal[None], len(pts), 0))
        ok = np.isfinite(d) & (t > 1e-6) & (d > 4 * grid.resolution)
        ratios.extend(d[ok] / t[ok])
    if not ratios:
        raise ValueError("no held-out pairs to calibrate the heuristic scale on")
    scale = float(np.quantile(ratios, quantile))
    log.info("heuristic scale %.3f (quantile %.2f of geodesic/T over %d pairs)", scale, quantile, len(ratios))
    return scale


LEARNED_BITSTAR_PRUNING = False
"""BIT* runs with graph pruning off when its heuristic is the learned field. In ompl 1.7.0 BIT* takes every
heuristic from ``motionCostHeuristic`` (cost-to-go = ``motionCostHeuristic(v, goal)``,
``bitstar/CostHelper.h:190-205``; the function of ``setCostToGoHeuristic`` is never called) and its pruning
trusts it to be a lower bound: ``ImplicitGraph.cpp:1249`` disconnects every vertex with g(v) + h(v, goal) >
c_best, which for an over-estimating h includes vertices of the current best path; their children lose their
parent (``ImplicitGraph.cpp:809-852``) while ``curGoalVertex_`` keeps the chain, and ``publishSolution`` ->
``bestPathFromGoalToStart`` follows the null parent (``BITstar.cpp:783``): the segfault. The learned T is an
estimate, not a bound, so a value above the true cost-to-go is possible; without pruning the heuristic still
orders BIT*'s queue. Measured on a toy problem (1.5 x Euclidean heuristic, 6 seeds): 6 of 6 crash with pruning,
0 of 6 without."""


def make_objective(scene, heuristic: str, model=None, scale: float = 1.0, planner: Optional[str] = None,
                   objective: str = "length"):
    """The optimising planners' objective (``length`` or ``time``) for a :class:`~fbnt_ompl.ompl.scene.Scene` and
    ``heuristic`` (:data:`~fbnt_ompl.ompl.registry.HEURISTICS`): the Euclidean bound, the learned T (``model``,
    scaled by ``scale``) as heuristic or as best estimate, or the Euclidean bound on the base class for seeding."""
    si = scene.si
    if objective not in OBJECTIVES:
        raise InputError(f"objective {objective!r}: expected one of {', '.join(OBJECTIVES)}")
    if heuristic in LEARNED_HEURISTICS and planner is not None and planner not in LEARNED_HEURISTIC_PLANNERS:
        raise InputError(f"planner {planner} does not take the learned heuristic; use one of "
                         f"{', '.join(LEARNED_HEURISTIC_PLANNERS)}")
    speed = model.cfg.speed if model is not None else None
    if objective == "time":
        if heuristic == "fbnt":
            return LearnedTravelTimeObjective(si, scene.world, scene.robot_radius, model, scale=scale)
        if heuristic == "fbnt-estimate":
            return EstimateTravelTimeObjective(si, scene.world, scene.robot_radius, model)
        if heuristic == "fbnt-seed":
            return SeedableTravelTimeObjective(si, scene.world, scene.robot_radius, speed)
        return TravelTimeObjective(si, scene.world, scene.robot_radius, speed)
    if heuristic == "fbnt":
        return FBNTCostToGo(si, model, scale=scale)
    if heuristic == "fbnt-estimate":
        return EstimateLengthObjective(si, model)
    if heuristic == "fbnt-seed":
        return SeedableLengthObjective(si)
    return path_length_objective(si)


def path_length_objective(si: ob.SpaceInformation) -> ob.OptimizationObjective:
    """OMPL's path-length objective with the Euclidean bound, constructed in C++.

    One constructed from Python is a boost.python wrapper: every cost OMPL combines or compares then first
    looks for a Python override under the GIL, which slows the planners that do the most cost arithmetic
    (AIT*'s reverse search most). A planner's ``setup()`` without an objective makes OMPL's own: it is taken
    from there.
    """
    pdef = ob.ProblemDefinition(si)
    maker = og.RRTstar(si)
    maker.setProblemDefinition(pdef)
    maker.setup()
    return pdef.getOptimizationObjective()


def apply_heuristic_rules(planner, name: str, heuristic: str) -> None:
    """Planner settings the learned heuristic needs: BIT* without pruning (see :data:`LEARNED_BITSTAR_PRUNING`)."""
    if name == "bitstar" and heuristic == "fbnt":
        planner.inner.setPruning(LEARNED_BITSTAR_PRUNING)
