"""Descent-based pair mining: train where the planner's descent actually goes (an addition to the paper).

The Eikonal loss is only enforced where pairs are sampled. Uniform pairs rarely land where a
bidirectional descent gets stuck: two ends pressed against opposite sides of an obstacle, where
the learnt ``T`` has a spurious local minimum (``|grad T|`` well below ``1/S*``). This module runs
the descent of the field being trained (compiled, guarded, on seeded query pairs in one connected
component) and keeps the pairs ``(qs_t, qg_t)`` met along the way. A stalled descent stays at its
sink for many steps, so the pool oversamples exactly those pairs. The loss is unchanged (eq. 8 or
the configured form); only where it is evaluated changes, like residual-based adaptive sampling in
PINNs. Switch: ``TrainConfig.mine_fraction`` (0 = off).
"""

from __future__ import annotations

import logging

import numpy as np

from fbnt_ompl.descent.descent import ClearanceGuard, extract_paths
from fbnt_ompl.field.fbnt import TimeField
from fbnt_ompl.core.world import GridWorld

log = logging.getLogger(__name__)


class DescentMiner:
    """Seeded source of start/goal pairs taken from descents of the current field.

    ``queries`` descents of at most ``max_steps`` steps per round; pairs are ``[m, d]`` arrays in metres.
    """

    def __init__(self, world: GridWorld, robot_radius: float, queries: int = 256, max_steps: int = 400,
                 seed: int = 0, jitter: float = 0.02):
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
        log.debug("mined %d pairs from %d descents (%d did not meet)", len(self.pool_s), len(qs), self.stalled)
        return len(self.pool_s)

    def draw(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``n`` pairs ``[n, d]`` x 2 drawn from the pool with Gaussian jitter (metres); empty if no pool."""
        if len(self.pool_s) == 0 or n <= 0:
            return np.empty((0, self.world.dim)), np.empty((0, self.world.dim))
        idx = self.rng.integers(len(self.pool_s), size=n)
        shape = (n, self.world.dim)
        return (self.pool_s[idx] + self.rng.normal(scale=self.jitter, size=shape),
                self.pool_g[idx] + self.rng.normal(scale=self.jitter, size=shape))
