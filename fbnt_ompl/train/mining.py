"""Descent-based pair mining: train where the planner's descent actually goes (an addition to the paper).

The Eikonal loss is only enforced where pairs are sampled. Uniform pairs rarely land where a
bidirectional descent gets stuck: two ends pressed against opposite sides of an obstacle, where
the learnt ``T`` has a spurious local minimum (``|grad T|`` well below ``1/S*``). This module runs
the descent of the field being trained (compiled, guarded, on seeded query pairs in one connected
component) and keeps the pairs ``(qs_t, qg_t)`` met along the way. A stalled descent stays at its
sink for many steps, so the pool oversamples exactly those pairs. The loss is unchanged (eq. 8 or
the configured form); only where it is evaluated changes, like residual-based adaptive sampling in
PINNs. Settings: ``TrainConfig.mining`` (``fraction`` 0 = off).

With a speed model (when the path-bound term is on) a round also refines its converged descents under the
travel-time objective and keeps, along each refined path, its points and the travel time to each: pairs of them
with the time between them are upper bounds of the optimal time (:meth:`DescentMiner.draw_bounds`). With
``chains``, queries whose descent stalled are planned with the planner's aids (subgoal chains through the current
field's graph, fallback, boundary following) and their refined paths join the bounds too.
"""

from __future__ import annotations

import logging

import numpy as np

from fbnt_ompl.core.paths import densify
from fbnt_ompl.field.speed import TravelTime
from fbnt_ompl.descent.descent import ClearanceGuard, extract_paths
from fbnt_ompl.descent.refine import PathRefiner
from fbnt_ompl.field.config import SpeedConfig
from fbnt_ompl.field.fbnt import TimeField
from fbnt_ompl.core.world import GridWorld

log = logging.getLogger(__name__)


BOUND_SPACING = 0.25
"""Spacing of the points kept along a refined path for the path bounds (metres)."""


class DescentMiner:
    """Seeded source of start/goal pairs taken from descents of the current field.

    ``queries`` descents of at most ``max_steps`` steps per round; pairs are ``[m, d]`` arrays in metres.
    """

    def __init__(self, world: GridWorld, robot_radius: float, queries: int = 256, max_steps: int = 400,
                 seed: int = 0, jitter: float = 0.02, bounds: SpeedConfig | None = None, chains: int = 0):
        self.world, self.r = world, float(robot_radius)
        self.queries, self.max_steps, self.jitter = int(queries), int(max_steps), float(jitter)
        self.rng = np.random.default_rng(seed)
        grid = world.planning_grid(robot_radius)
        self.guard = ClearanceGuard.from_world(world, robot_radius, grid=grid)
        labels = grid.components(robot_radius)
        self._cells = np.argwhere(labels > 0)  # [c, d] robot-free cells of the planning grid
        self._labels = labels[tuple(self._cells.T)]  # [c]
        self._origin, self._res = np.asarray(grid.origin, float), float(grid.resolution)
        self.pool_s = np.empty((0, world.dim))
        """Starts of the mined pairs ``[m, d]`` of the last round."""
        self.pool_g = np.empty((0, world.dim))
        """Goals of the mined pairs ``[m, d]``."""
        self.stalled = 0
        """Descents of the last round whose ends did not meet."""
        self.refiner = PathRefiner.from_world(world, robot_radius, bounds) if bounds is not None else None
        """Refines converged descents for the path bounds (None: no bounds)."""
        self.bound_points = np.empty((0, world.dim))
        """Points along the refined paths of the last round ``[p, d]``, path after path."""
        self.bound_times = np.empty(0)
        """Travel time from its path's start to each point ``[p]`` (seconds)."""
        self.bound_paths = np.empty((0, 2), np.int64)
        """First point and point count of each refined path ``[k, 2]``."""
        self.chains = int(chains) if bounds is not None else 0
        """Stalled queries per round planned with the aids for the bounds (0: converged descents only)."""
        self.chained = 0
        """Paths of the last round that the aids found for stalled queries."""
        self._graph = None
        self._rounds = 0

    def _queries(self) -> tuple[np.ndarray, np.ndarray]:
        """Query pairs ``[n, d]`` x 2 in one component each (grid cells; the validator is not needed here)."""
        if len(self._cells) == 0:
            return np.empty((0, self.world.dim)), np.empty((0, self.world.dim))
        n = self.queries
        a = self.rng.integers(len(self._cells), size=4 * n)
        b = self.rng.integers(len(self._cells), size=4 * n)
        ok = np.nonzero(self._labels[a] == self._labels[b])[0][:n]
        return self._in_cells(a[ok]), self._in_cells(b[ok])

    def _in_cells(self, idx: np.ndarray) -> np.ndarray:
        """A random point ``[m, d]`` (metres) in the middle half of each robot-free cell ``idx [m]``."""
        frac = self.rng.uniform(0.25, 0.75, (len(idx), self.world.dim))
        return self._origin + (self._cells[idx] + frac) * self._res

    def mine(self, model: TimeField) -> int:
        """Run one round on ``model``'s current weights; returns the number of pairs in the pool."""
        qs, qg = self._queries()
        if len(qs) == 0:
            return 0
        res = extract_paths(model.fast, qs, qg, max_steps=self.max_steps, patience=self.max_steps // 3,
                            guard=self.guard, keep_traces=True)
        self.pool_s = np.concatenate([t[0] for t in res.traces])
        self.pool_g = np.concatenate([t[1] for t in res.traces])
        self.stalled = int((~res.converged).sum())
        if self.refiner is not None:
            paths = [p for p, c in zip(res.paths, res.converged) if c]
            if self.chains:
                todo = np.flatnonzero(~res.converged)[: self.chains]
                paths += self._planned(model, qs[todo], qg[todo])
            self._bounds(paths)
        self._rounds += 1
        log.debug("mined %d pairs from %d descents (%d did not meet)", len(self.pool_s), len(qs), self.stalled)
        return len(self.pool_s)

    def _planned(self, model: TimeField, qs: np.ndarray, qg: np.ndarray) -> list:
        """Paths the planner's aids find for queries ``qs, qg [m, d]`` on ``model``'s current weights (subgoal chains
        through its graph, rebuilt every fourth round, then fallback and following), clear on the distance grid."""
        from fbnt_ompl.descent.options import DescentOptions
        from fbnt_ompl.descent.subgoals import build_graph, descend_or_chain

        self.chained = 0
        if len(qs) == 0:
            return []
        if self._graph is None or self._rounds % 4 == 0:
            self._graph = build_graph(model.fast, self.world, self.r, self.guard)
        res = descend_or_chain(model.fast, self.world, self.r, self.guard, self._graph, qs, qg,
                               DescentOptions(refine=False))
        found = [p for p, c in zip(res.paths, res.converged) if c]
        self.chained = len(found)
        return found

    def _bounds(self, paths: list) -> None:
        """Refine ``paths`` and keep their points every :data:`BOUND_SPACING` metres with the time to each."""
        pts, times, spans = [], [], []
        first = 0
        for p in paths:
            q = densify(self.refiner.refine(p, lambda c: True), BOUND_SPACING)  # [m, d]
            if len(q) < 2:
                continue
            seg = TravelTime(self.refiner.args, self.refiner.step).segments(q[:-1], q[1:])  # [m - 1] seconds
            pts.append(q)
            times.append(np.r_[0.0, np.cumsum(seg)])
            spans.append((first, len(q)))
            first += len(q)
        if pts:
            self.bound_points, self.bound_times = np.concatenate(pts), np.concatenate(times)
            self.bound_paths = np.array(spans, np.int64)

    def draw_bounds(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``n`` pairs ``a, b [n, d]`` along the last round's refined paths and the travel time ``c [n]`` between
        them along the path (seconds, an upper bound of the optimal time); empty without paths."""
        if len(self.bound_paths) == 0 or n <= 0:
            d = self.world.dim
            return np.empty((0, d)), np.empty((0, d)), np.empty(0)
        k = self.rng.integers(len(self.bound_paths), size=n)
        start, count = self.bound_paths[k, 0], self.bound_paths[k, 1]  # [n]
        i = start + (self.rng.random(n) * count).astype(np.int64)
        j = start + (self.rng.random(n) * count).astype(np.int64)
        return self.bound_points[i], self.bound_points[j], np.abs(self.bound_times[j] - self.bound_times[i])

    def draw(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``n`` pairs ``[n, d]`` x 2 drawn from the pool with Gaussian jitter (metres); empty if no pool."""
        if len(self.pool_s) == 0 or n <= 0:
            return np.empty((0, self.world.dim)), np.empty((0, self.world.dim))
        idx = self.rng.integers(len(self.pool_s), size=n)
        shape = (n, self.world.dim)
        return (self.pool_s[idx] + self.rng.normal(scale=self.jitter, size=shape),
                self.pool_g[idx] + self.rng.normal(scale=self.jitter, size=shape))
