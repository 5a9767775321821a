"""Seeding OMPL's planners with the learned planner's path: a state sampler that hands out the path's states first.

The way OMPL's maintainers describe to reuse a known path with any planner (ompl/ompl issue #751): install a
state sampler allocator on the state space whose sampler returns the path's states first and then samples as
before. RRT* draws from the space's sampler directly. The informed planners (BIT*, AIT*, EIT*) draw through the
objective's informed sampler. In the 1.7.0 bindings an objective cannot hand one back from Python: no converter
to ``std::shared_ptr<InformedSampler>`` is registered, for a Python subclass of ``PathLengthDirectInfSampler`` or
for OMPL's own. The path-length objective's direct sampler takes the space's *default* sampler, so it never sees
an installed allocator. OMPL's base objective's informed sampler (``RejectionInfSampler``) draws from
``allocStateSampler()``, which does. So seeded informed planners run with the objectives of
:class:`~fbnt_ompl.ompl.objectives.SeedableTravelTimeObjective` and
:class:`~fbnt_ompl.ompl.objectives.SeedableLengthObjective`: the same costs on the base class, informed by rejection.

That rejection sampler is asked for without a limit of tries: on a straight optimum (a query in sight) its informed
set has no area, so such queries are not seeded (the planner then runs under the Euclidean objective, see
:class:`~fbnt_ompl.ompl.planners.sampling.WrappedPlanner`), and AIT*, which overran its time limit seeded, is refused
(:data:`~fbnt_ompl.ompl.registry.UNSEEDABLE`).

:class:`FieldSeeder` solves the query with :class:`~fbnt_ompl.ompl.planners.fbnt.FBNTPlanner` under the planner's
own termination condition, so its time is part of the planner's time. It returns the path's states about
:attr:`FieldSeeder.spacing` apart: close enough for the planners' nearest-neighbour graphs to join them, and few
enough that a long path leaves room in BIT*'s first batch of samples (100 by default) for samples off the path and
adds few edges to check among the seeds.
"""

from __future__ import annotations

import time
from typing import Optional

import numpy as np

from fbnt_ompl.core.paths import densify
from fbnt_ompl.ompl import ob
from fbnt_ompl.ompl.setup import path_to_array, to_state


DEFAULT_SPACING = 2.0
"""Metres between seed states along the field's path, unless the robot is larger (see :class:`FieldSeeder`)."""


class SeededStateSampler(ob.StateSampler):
    """A state sampler of ``space`` that returns ``seeds [k, d]`` (metres) in order, then samples as the space's
    default sampler does."""

    def __init__(self, space: ob.StateSpace, seeds: np.ndarray):
        super().__init__(space)
        self._base = space.allocDefaultStateSampler()
        self._seeds = [tuple(float(v) for v in p) for p in np.asarray(seeds, float)]
        self._next = 0
        self.calls = 0
        """``sampleUniform`` calls so far (seeds included)."""

    @property
    def used(self) -> int:
        """Seeds handed out so far."""
        return self._next

    def sampleUniform(self, state) -> None:  # noqa: N802 (OMPL API)
        self.calls += 1
        if self._next < len(self._seeds):
            for i, v in enumerate(self._seeds[self._next]):
                state[i] = v
            self._next += 1
            return
        self._base.sampleUniform(state)

    def sampleUniformNear(self, state, near, distance: float) -> None:  # noqa: N802 (OMPL API)
        self._base.sampleUniformNear(state, near, distance)

    def sampleGaussian(self, state, mean, stddev: float) -> None:  # noqa: N802 (OMPL API)
        self._base.sampleGaussian(state, mean, stddev)


class SeedInstaller:
    """Installs a :class:`SeededStateSampler` allocator on a state space for one solve, and removes it."""

    def __init__(self, space: ob.StateSpace):
        self.space = space
        self.samplers: list[SeededStateSampler] = []
        """The samplers the planner allocated during the last solve (kept alive while OMPL holds them)."""
        self._allocator = None

    def install(self, seeds: np.ndarray) -> None:
        """Every sampler the space allocates from now on returns ``seeds [k, d]`` first."""
        self.samplers = []
        seeds = np.asarray(seeds, float)

        def alloc(space):
            s = SeededStateSampler(space, seeds)
            self.samplers.append(s)
            return s

        self._allocator = ob.StateSamplerAllocator(alloc)
        self.space.setStateSamplerAllocator(self._allocator)

    def remove(self) -> None:
        """The space's own sampler again."""
        self.space.clearStateSamplerAllocator()

    @property
    def used(self) -> int:
        """Seeds the allocated samplers handed out during the last solve."""
        return sum(s.used for s in self.samplers)


class FieldSeeder:
    """The learned planner's path of a query as seed states (see the module text)."""

    def __init__(self, si: ob.SpaceInformation, model, world, robot_radius: float, spacing: Optional[float] = None):
        from fbnt_ompl.ompl.planners.fbnt import FBNTPlanner

        self.si = si
        self.planner = FBNTPlanner(si, model, world=world, robot_radius=robot_radius)
        """The learned planner (its defaults) that finds the seed path."""
        self.planner.setup()
        self.spacing = float(spacing) if spacing is not None else max(DEFAULT_SPACING, 2.5 * robot_radius)
        """Distance between seed states along the path (metres): :data:`DEFAULT_SPACING`, or 2.5 robot radii where
        that is more."""
        self.seconds = 0.0
        """Seconds the last call took (inside the calling planner's time)."""
        self.path: Optional[np.ndarray] = None
        """The last seed path ``[n, d]`` (None when the learned planner found none)."""

    def __call__(self, start: np.ndarray, goal: np.ndarray, ptc) -> Optional[np.ndarray]:
        """Seed states ``[k, d]`` from ``start`` to ``goal`` (ends excluded), or None without an exact path or where
        the straight motion is valid (nothing to seed: the planner's first edge is the path)."""
        t0 = time.perf_counter()
        space = self.si.getStateSpace()
        a, b = to_state(space, start), to_state(space, goal)
        self.path = None
        if self.si.checkMotion(a(), b()):
            self.seconds = time.perf_counter() - t0
            return None
        pdef = ob.ProblemDefinition(self.si)
        pdef.setStartAndGoalStates(a, b)
        self.planner.clearQuery()
        self.planner.setProblemDefinition(pdef)
        status = self.planner.solve(ptc)
        if status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION:
            self.path = path_to_array(pdef.getSolutionPath(), self.planner.dim)
        self.seconds = time.perf_counter() - t0
        if self.path is None or len(self.path) < 2:
            return None
        return densify(self.path, self.spacing)[1:-1]
