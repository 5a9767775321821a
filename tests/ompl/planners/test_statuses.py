"""Every planner of PLANNERS reports the exact OMPL status for an invalid start, an invalid goal and a crash.

The crash comes from faulty collision checking: a state validity checker that raises for every state other
than the query's start and goal, and a motion validator that raises on every call. Each planner meets one of
the two (the sampling planners when they extend or check a motion or a sample, EIT* through its own state
checks, FMM and FBNT when they check their path), and must catch the exception inside ``solve`` and return
``CRASH`` (``ot.Benchmark`` aborts, and a C++ planner with progress properties terminates the process, when an
exception escapes ``solve``).
"""

from __future__ import annotations

import numpy as np
import pytest

from fbnt_ompl.ompl import ob
from fbnt_ompl.ompl.setup import DiscMotionValidator, DiscValidityChecker, motion_resolution, to_state
from fbnt_ompl.ompl.planners import PLANNERS, make_planner, status_name
from fbnt_ompl.ompl.scene import Scene

R = 0.1
FREE_A = np.array([0.5, 0.5])
FREE_B = np.array([3.5, 2.5])
IN_BOX = np.array([2.0, 1.5])  # centre of the open room's 0.6 m box
LIMIT_S = 2.0
SLACK_S = 1.0
"""Every status here is decided without planning: each solve must return well within the limit."""


class RaisingChecker(DiscValidityChecker):
    """Valid only at the ``allowed`` points (the query's ends); raises for any other state."""

    def __init__(self, si, collision, allowed):
        super().__init__(si, collision)
        self.allowed = np.asarray(allowed, float)

    def isValid(self, state) -> bool:  # noqa: N802 (OMPL API)
        q = np.array([state[0], state[1]])
        if np.min(np.linalg.norm(self.allowed - q, axis=1)) < 1e-9:
            return super().isValid(state)
        raise RuntimeError("validity checker bug")


class RaisingMotionValidator(DiscMotionValidator):
    """Raises on every motion check."""

    def checkMotion(self, s1, s2, last_valid=None) -> bool:  # noqa: N802 (OMPL API)
        raise RuntimeError("motion validator bug")


def _setup(world, start, goal, faulty: bool = False):
    scene = Scene.build(world, R)
    ss, si = scene.ss, scene.si
    if faulty:
        ss.setStateValidityChecker(RaisingChecker(si, scene.collision, [start, goal]))
        si.setMotionValidator(RaisingMotionValidator(si, scene.collision, motion_resolution(world, R)))
    space = ss.getStateSpace()
    ss.setStartAndGoalStates(to_state(space, start), to_state(space, goal))
    return scene


def _planner(name, scene, model, baselines=None):
    if name == "fbnt":
        return make_planner(name, scene, model=model)
    if name in ("ntfields", "pntfields"):
        return make_planner(name, scene, model=baselines[name])
    return make_planner(name, scene)


CASES = {
    "invalid_start": (IN_BOX, FREE_B, False, ob.PlannerStatus.INVALID_START),
    "invalid_goal": (FREE_A, IN_BOX, False, ob.PlannerStatus.INVALID_GOAL),
    "crash": (FREE_A, FREE_B, True, ob.PlannerStatus.CRASH),
}


def test_every_planner_is_covered():
    assert set(PLANNERS) == {"rrtconnect", "lazyprm", "lazyprmstar", "bitstar", "aitstar", "eitstar", "prm",
                             "rrtstar", "fmm", "gridastar", "fbnt", "ntfields", "pntfields"}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("name", PLANNERS)
def test_exact_status(trained_room, trained_baselines, name, case):
    world, model = trained_room
    start, goal, faulty, expected = CASES[case]
    scene = _setup(world, start, goal, faulty)
    ss = scene.ss
    ss.setPlanner(_planner(name, scene, model, trained_baselines))
    status = ss.solve(LIMIT_S)
    assert status.getStatus() == expected, (name, case, status_name(status))
    assert not ss.haveExactSolutionPath()
    assert ss.getLastPlanComputationTime() < LIMIT_S + SLACK_S


@pytest.mark.parametrize("name", PLANNERS)
def test_valid_query_after_crash_is_solved(trained_room, trained_baselines, name):
    """The crash case is only a crash of faulty checking: the same query with sound checking is solved."""
    world, model = trained_room
    scene = _setup(world, FREE_A, FREE_B)
    ss = scene.ss
    ss.setPlanner(_planner(name, scene, model, trained_baselines))
    assert ss.solve(0.5).getStatus() == ob.PlannerStatus.EXACT_SOLUTION, name
