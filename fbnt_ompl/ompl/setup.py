"""Thin OMPL layer for a world and a disc/sphere robot: state space, validity checker, SimpleSetup.

OMPL's camelCase lives here (and in the planner classes); the rest of the package passes numpy
points in metres.
"""

from __future__ import annotations

import numpy as np

from fbnt_ompl.ompl import ob, og
from fbnt_ompl.core.collision import CollisionModel, motion_resolution  # noqa: F401 (part of this layer's API)
from fbnt_ompl.core.paths import densify
from fbnt_ompl.core.world import GridWorld


SURE_FREE_CELLS = 2.0
"""Points of a mesh world whose voxel distance exceeds the robot radius by this many cells skip the FCL query: the
voxel distance agrees with FCL to within half a cell, so they are collision-free in FCL too."""


def first_collision(collision: CollisionModel, points: np.ndarray) -> int:
    """Index of the first of ``points [n, d]`` where the robot collides, or -1 if none does.

    Where FCL's obstacles are the grid's cells (a world without a mesh), the exact grid test decides
    (:meth:`~fbnt_ompl.core.collision.CollisionModel.first_hit`, stricter than FCL by a hair). A mesh world's points go
    to FCL one by one, but for those its voxel distance proves free (:data:`SURE_FREE_CELLS`).
    """
    hit = collision.first_hit(points)  # FCL's obstacles are the grid's cells: the exact grid test, in one call
    if hit is not None:
        return hit
    world = collision.world
    inside = world.in_bounds(points)
    margin = world.distance(points) - collision.robot_radius  # [n]
    unsure = np.flatnonzero(~inside | (margin < SURE_FREE_CELLS * world.resolution))
    for k in unsure:
        if not inside[k] or collision.in_collision(points[k]):
            return int(k)
    return -1


class DiscValidityChecker(ob.StateValidityChecker):
    """Valid = inside the bounds and the robot disc/sphere free of the obstacles (:func:`first_collision`: the exact
    grid test on occupancy grids, FCL on meshes)."""

    def __init__(self, si: ob.SpaceInformation, collision: CollisionModel):
        super().__init__(si)
        self._si = si
        self.collision = collision
        self._dim = collision.world.dim
        self.calls = 0
        """Number of ``isValid`` calls so far (for profiling and tests)."""
        self.motion: "DiscMotionValidator | None" = None
        """The motion validator :func:`make_simple_setup` paired with this checker (see :func:`own_motion_validator`)."""

    def isValid(self, state) -> bool:  # noqa: N802 (OMPL API)
        self.calls += 1
        if not self._si.satisfiesBounds(state):
            return False
        return first_collision(self.collision, np.array([[state[i] for i in range(self._dim)]])) < 0

    def clearance(self, state) -> float:  # noqa: D102 (OMPL API)
        return max(self.collision.clearance([state[i] for i in range(self._dim)]), 0.0)


class DiscMotionValidator(ob.MotionValidator):
    """Checks a straight motion at :func:`motion_resolution` steps in one vectorised call.

    Equivalent to OMPL's discrete motion validator over the same collision test (every interior state and
    the end state are checked), but a motion costs one Python call instead of one per state.
    """

    def __init__(self, si: ob.SpaceInformation, collision: CollisionModel, step: float):
        super().__init__(si)
        self._space = si.getStateSpace()
        self.collision = collision
        self.step = float(step)
        """Distance in metres between checked states."""
        self._dim = collision.world.dim
        self.calls = 0
        """Number of ``checkMotion`` calls so far."""

    def check_polyline(self, points: np.ndarray) -> bool:
        """Whether every motion of the polyline ``points [n, d]`` passes :meth:`checkMotion`: the same interior and
        end states of each motion, checked in one vectorised call (``points[0]`` is not checked, as in OMPL)."""
        hit = self.collision.first_hit_along(points, self.step)  # the same points, made and tested in one call
        if hit is None:
            hit = first_collision(self.collision, densify(points, self.step)[1:])
        return hit < 0

    def checkMotion(self, s1, s2, last_valid=None) -> bool:  # noqa: N802 (OMPL API)
        self.calls += 1
        a = state_to_array(s1, self._dim)
        b = state_to_array(s2, self._dim)
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / self.step)))
        ts = np.arange(1, n + 1) / n  # [n]: interior states and the end state
        k = first_collision(self.collision, a + ts[:, None] * (b - a))
        if k < 0:
            return True
        if last_valid is not None:  # OMPL's overload: report the last valid state and its fraction
            t = float(ts[k - 1]) if k > 0 else 0.0
            last_valid.second = t
            if last_valid.first is not None:
                self._space.interpolate(s1, s2, t, last_valid.first)
        return False


def real_vector_space(dim: int) -> ob.RealVectorStateSpace:
    """An OMPL ``RealVectorStateSpace`` of dimension ``dim`` (2 or 3) constructed in C++.

    A space constructed from Python is a boost.python wrapper whose every virtual call (``distance``,
    ``interpolate``, ...) first looks for a Python override under the GIL; OMPL's planners call ``distance``
    millions of times. The position subspace of ``SE2StateSpace`` / ``SE3StateSpace`` is a plain C++
    ``RealVectorStateSpace`` of dimension 2 / 3, held by a shared pointer that outlives its parent.
    """
    if dim == 2:
        return ob.SE2StateSpace().getSubspace(0)
    if dim == 3:
        return ob.SE3StateSpace().getSubspace(0)
    raise ValueError(f"state dimension {dim}: expected 2 or 3")


def make_space(world: GridWorld) -> ob.RealVectorStateSpace:
    """A real vector space of the world's dimension bounded by the map, in metres (:func:`real_vector_space`)."""
    space = real_vector_space(world.dim)
    bounds = ob.RealVectorBounds(world.dim)
    for k in range(world.dim):
        bounds.setLow(k, float(world.lo[k]))
        bounds.setHigh(k, float(world.hi[k]))
    space.setBounds(bounds)
    return space


def make_simple_setup(world: GridWorld, robot_radius: float, collision: CollisionModel | None = None) -> og.SimpleSetup:
    """A ready ``SimpleSetup`` for ``world`` and a robot of ``robot_radius`` metres.

    The validity checker is a :class:`DiscValidityChecker` over the FCL model ``collision`` (built when
    None), motions are checked by a :class:`DiscMotionValidator` every :func:`motion_resolution` metres.
    OMPL holds both Python objects (``si.getStateValidityChecker()`` returns the checker);
    :class:`fbnt_ompl.ompl.scene.Scene` keeps the world, radius and collision model next to the setup.
    """
    collision = collision or CollisionModel(world, robot_radius)
    space = make_space(world)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()
    checker = DiscValidityChecker(si, collision)
    ss.setStateValidityChecker(checker)
    step = motion_resolution(world, robot_radius)
    si.setStateValidityCheckingResolution(step / space.getMaximumExtent())
    checker.motion = DiscMotionValidator(si, collision, step)
    si.setMotionValidator(checker.motion)
    # what the checks use, made or loaded now and not inside the first timed query: the grid test's compiled code, or a
    # mesh world's distance grid
    if collision.first_hit(np.asarray(world.lo, float)[None]) is None:
        world.signed_distance_grid
    si.setup()
    return ss


def own_motion_validator(si: ob.SpaceInformation) -> "DiscMotionValidator | None":
    """The :class:`DiscMotionValidator` that checks ``si``'s motions, or None when ``si`` checks them otherwise.

    The 1.7.0 bindings cannot hand a Python motion validator back (``si.getMotionValidator()`` raises), so it is
    found through the validity checker (:func:`make_simple_setup` pairs them) and confirmed by one
    ``si.checkMotion`` that must reach it.
    """
    try:
        motion = getattr(si.getStateValidityChecker(), "motion", None)
        if not isinstance(motion, DiscMotionValidator):
            return None
        space = si.getStateSpace()
        a = to_state(space, motion.collision.world.lo)
        before = motion.calls
        si.checkMotion(a(), a())
        return motion if motion.calls == before + 1 else None
    except Exception:  # noqa: BLE001 (a C++ checker the bindings cannot convert: not ours)
        return None


def to_state(space, q) -> ob.State:
    """An OMPL state holding the metric point ``q``."""
    s = ob.State(space)
    for i, v in enumerate(q):
        s[i] = float(v)
    return s


def state_to_array(state, dim: int) -> np.ndarray:
    """The metric coordinates of an OMPL state, ``[dim]``."""
    return np.array([state[i] for i in range(dim)])


def path_to_array(path: og.PathGeometric, dim: int) -> np.ndarray:
    """Waypoints of an OMPL geometric path, ``[n, dim]``."""
    return np.array([[path.getState(k)[i] for i in range(dim)] for k in range(path.getStateCount())]).reshape(-1, dim)


def array_to_path(si: ob.SpaceInformation, points: np.ndarray) -> og.PathGeometric:
    """An OMPL ``PathGeometric`` through the metric points ``[n, d]``."""
    path = og.PathGeometric(si)
    state = ob.State(si.getStateSpace())  # one scratch state: append() copies it (SpaceInformation::cloneState)
    for q in np.asarray(points, float).tolist():
        for i, v in enumerate(q):
            state[i] = v
        path.append(state())
    return path
