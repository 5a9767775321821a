"""The learned cost-to-go as an OMPL objective for sampling planners (BIT*, AIT*, EIT*, LazyPRM*, FMT).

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
from typing import Optional

import numpy as np

from fbnt_ompl._ompl import ob
from fbnt_ompl.field.fast import FastField
from fbnt_ompl.field.model import TimeField
from fbnt_ompl.ompl_setup import state_to_array

log = logging.getLogger(__name__)


class FBNTCostToGo(ob.PathLengthOptimizationObjective):
    """Path length with the learned time field as motion-cost and cost-to-go heuristic."""

    def __init__(self, si: ob.SpaceInformation, model: TimeField, scale: float = 1.0, form: str = "metric"):
        super().__init__(si)
        if not scale > 0:
            raise ValueError(f"heuristic scale {scale}: expected a positive factor")
        if form not in ("metric", "time"):
            raise ValueError(f"heuristic form {form!r}: expected 'metric' or 'time'")
        self.model = model
        self.fast = FastField(model)
        """Compiled evaluation of the field (embeddings of single states)."""
        self.scale = float(scale)
        """Factor applied to the field (<= 1 moves the heuristic towards admissible)."""
        self.form = form
        """"time": ``T(a, b)`` itself (eq. 6). "metric": ``alpha beta max_i |Phi_i(a) - Phi_i(b)|``, the
        hard maximum that eq. 6's logsumexp smooths: at most ``alpha log k`` above T, and a true metric
        (triangle inequality). T itself breaks the triangle inequality on a few percent of triples, and
        BIT* in ompl 1.7.0 was seen to crash (segfault) with such a heuristic."""
        self.dim = si.getStateDimension()
        self.calls = {"motion": 0, "cost_to_go": 0}
        """How often OMPL called each heuristic (for profiling and tests)."""
        self.cache_size = 200_000
        """Most embeddings kept (the cache is emptied when full)."""
        self._cache: dict[bytes, np.ndarray] = {}
        self._heuristic = ob.CostToGoHeuristic(self._cost_to_go)  # keep a reference alive
        self.setCostToGoHeuristic(self._heuristic)

    def time(self, a: np.ndarray, b: np.ndarray) -> float:
        """The heuristic between two points in metres (see :attr:`form` and :attr:`scale`)."""
        ea, eb = self._embed(a), self._embed(b)
        if self.form == "time":
            return self.scale * float(self.model.time_from_embeddings_np(ea, eb))
        m = self.model.cfg.model
        return self.scale * m.alpha * m.beta * float(np.abs(ea - eb).max())

    def _embed(self, q: np.ndarray) -> np.ndarray:
        """Embedding ``[k]`` of one point, cached by its coordinates (sampling planners revisit their samples)."""
        key = q.tobytes()
        e = self._cache.get(key)
        if e is None:
            if len(self._cache) >= self.cache_size:
                self._cache.clear()
            e = self._cache[key] = self.fast.embed_np(q[None])[0][0]
        return e

    def motionCostHeuristic(self, s1, s2) -> ob.Cost:  # noqa: N802 (OMPL API)
        self.calls["motion"] += 1
        return ob.Cost(self.time(state_to_array(s1, self.dim), state_to_array(s2, self.dim)))

    def _cost_to_go(self, state, goal) -> ob.Cost:
        self.calls["cost_to_go"] += 1
        g = _goal_point(goal, self.dim)
        if g is None:
            return ob.Cost(0.0)
        return ob.Cost(self.time(state_to_array(state, self.dim), g))


def _goal_point(goal, dim: int) -> Optional[np.ndarray]:
    """The goal state of a ``GoalState`` (None for other goal types)."""
    try:
        return state_to_array(goal.getState(), dim)
    except AttributeError:
        return None


def calibrate_scale(model: TimeField, world, robot_radius: float, n_goals: int = 4, n_per_goal: int = 50,
                    quantile: float = 0.05, seed: int = 0) -> float:
    """A scale so that ``scale * T <= geodesic length`` on all but ``quantile`` of held-out pairs.

    Geodesic lengths come from unit-speed fast marching on the robot's free cells.
    """
    from fbnt_ompl.collision import CollisionModel
    from fbnt_ompl.geodesic import travel_time
    from fbnt_ompl.queries import sample_free_points

    rng = np.random.default_rng(seed)
    grid = world.planning_grid(robot_radius)
    blocked = ~grid.robot_free_mask(robot_radius)
    collision, labels = CollisionModel(world, robot_radius), grid.components(robot_radius)  # built once
    ratios = []
    for _ in range(n_goals):
        (goal,), _ = sample_free_points(world, robot_radius, 1, rng, collision, labels)
        geo = travel_time(grid, goal, np.ones(grid.occupied.shape), blocked)
        pts, _ = sample_free_points(world, robot_radius, n_per_goal, rng, collision, labels)
        d = geo[tuple(grid.to_cell(pts).T)]
        t, _ = model.time_and_grad(pts, np.repeat(goal[None], len(pts), 0))
        ok = np.isfinite(d) & (t > 1e-6) & (d > 4 * grid.resolution)
        ratios.extend(d[ok] / t[ok])
    if not ratios:
        raise ValueError("no held-out pairs to calibrate the heuristic scale on")
    scale = float(np.quantile(ratios, quantile))
    log.info("heuristic scale %.3f (quantile %.2f of geodesic/T over %d pairs)", scale, quantile, len(ratios))
    return scale
