"""OMPL's RRTConnect and LazyPRM through PlanSession on small_house: every path valid, LazyPRM keeps its roadmap.

OMPL's random generator takes a seed only once per process (before its first number), so these planners
draw from a stream that depends on which tests ran before: every assertion here holds for any stream.
"""

from __future__ import annotations

import numpy as np
import pytest

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.ompl.planners import PLANNERS, make_planner, status_name
from fbnt_ompl.ompl.planners.sampling import reset_query
from fbnt_ompl.ompl import ob
from fbnt_ompl.ompl.session import PlanSession, plan_summary
from fbnt_ompl.core.queries import sample_queries
from fbnt_ompl.core.world import GridWorld

R = 0.2
CONTRACT = {"start", "goal", "planner", "status", "time_s", "path", "length", "valid", "min_clearance"}


@pytest.fixture(scope="module")
def queries(small_house):
    return sample_queries(small_house, R, 20, seed=2024)


@pytest.mark.parametrize("planner", ["rrtconnect", "lazyprm"])
def test_solves_20_queries_validly(small_house, queries, planner):
    session = PlanSession(small_house, R, planner)
    records = []
    for q in queries:
        session.check_query(q[:2], q[2:])
        rec = session.solve(q[:2], q[2:], 5.0)
        records.append(rec)
        assert set(rec) == CONTRACT, rec.get("reason")
        assert rec["status"] == "exact"
        assert rec["valid"], rec.get("reason")
        path = np.asarray(rec["path"])
        np.testing.assert_allclose(path[0], q[:2], atol=1e-5)
        np.testing.assert_allclose(path[-1], q[2:], atol=1e-5)
        # judged again independently by the session's validator
        v = session.validator(path, q[:2], q[2:])
        assert v.valid and v.length == pytest.approx(rec["length"])
        assert rec["min_clearance"] > 0
        assert rec["length"] >= np.linalg.norm(q[2:] - q[:2]) - 1e-6
        assert 0 < rec["time_s"] < 5.0 + 1.0
    s = plan_summary(records)
    assert s["queries"] == 20 and s["success"] == 1.0


def test_lazyprm_keeps_roadmap(small_house, queries):
    session = PlanSession(small_house, R, "lazyprm")
    planner = session.planner
    counts = []
    for q in queries[:10]:
        rec = session.solve(q[:2], q[2:], 5.0)
        assert rec["valid"], rec.get("reason")
        after = planner.milestoneCount()
        reset_query(planner)  # what the next solve does first
        counts.append((after, planner.milestoneCount()))
    # between queries (the reset before the next solve) no milestone is dropped
    assert all(kept == after for after, kept in counts), counts
    # the roadmap keeps growing on the whole (lazy collision checks may remove a few invalid ones during a solve)
    assert counts[-1][0] > counts[0][0]
    assert counts[-1][0] > 20


def test_build_roadmap(small_house):
    session = PlanSession(small_house, R, "lazyprm", seed=4)
    t = session.build_roadmap(3, time_limit=2.0)
    assert t > 0 and session.roadmap_time_s == t
    assert session.planner.milestoneCount() > 0
    rrt = PlanSession(small_house, R, "rrtconnect", seed=4)
    assert rrt.build_roadmap(3) == 0.0


def test_rrtconnect_is_cleared_between_queries(small_house, queries):
    """RRTConnect's trees go between queries (its clearQuery recurses in the 1.7.0 bindings; clear() is used)."""
    session = PlanSession(small_house, R, "rrtconnect")
    for q in queries[:3]:
        assert session.solve(q[:2], q[2:], 5.0)["valid"]
    pd = ob.PlannerData(session.ss.getSpaceInformation())
    reset_query(session.planner)
    session.planner.getPlannerData(pd)
    assert pd.numVertices() == 0


def test_unreachable_goal_is_not_valid():
    """Start and goal in two rooms split by a full wall: no exact path, and nothing the validator accepts."""
    occ = np.zeros((60, 30), bool)
    occ[28:32, :] = True
    w = GridWorld(occ, 0.1, np.zeros(2))
    a, b = np.array([1.0, 1.5]), np.array([5.0, 1.5])
    session = PlanSession(w, R, "rrtconnect")
    session.check_query(a, b)  # both ends are free: the query is well-formed, just infeasible
    rec = session.solve(a, b, 0.3)
    # RRTConnect hands over its tree's closest approach when the time is up: never exact, never a bare timeout
    assert rec["status"] == "approximate"
    assert not rec["valid"] and "goal" in rec["reason"]
    assert 0.3 - 0.01 <= rec["time_s"] < 0.3 + 1.0  # OMPL's clock and ours may differ by a few ms


def test_session_input_errors(small_house):
    with pytest.raises(InputError, match="radius"):
        PlanSession(small_house, -0.1, "rrtconnect")
    with pytest.raises(InputError, match="planner"):
        PlanSession(small_house, R, "nosuchplanner")
    session = PlanSession(small_house, R, "rrtconnect")
    free = small_house.origin + (np.argwhere(small_house.signed_distance_grid > 0.6)[0] + 0.5) * small_house.resolution
    wall = small_house.origin + (np.argwhere(small_house.signed_distance_grid < -0.2)[0] + 0.5) * small_house.resolution
    with pytest.raises(InputError, match="collision"):
        session.check_query(wall, free)
    with pytest.raises(InputError, match="outside the map"):
        session.check_query(free, [40.0, 0.0], index=3)
    with pytest.raises(InputError, match="query 3: goal"):
        session.check_query(free, [40.0, 0.0], index=3)
    with pytest.raises(InputError, match="coordinates"):
        session.check_query(free, [1.0, 2.0, 3.0])


def test_factory_and_status_names(small_house):
    assert {"rrtconnect", "lazyprm", "fmm"} <= set(PLANNERS)
    session = PlanSession(small_house, R, "rrtconnect")
    lazy = make_planner("lazyprm", session.scene)
    assert isinstance(lazy, ob.Planner) and lazy.getName() == "LazyPRM"
    with pytest.raises(ValueError, match="planner 'bogus': expected one of"):
        make_planner("bogus", session.scene)
    assert status_name(ob.PlannerStatus.EXACT_SOLUTION) == "exact"
    assert status_name(ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)) == "timeout"
    assert status_name(ob.PlannerStatus(ob.PlannerStatus.INVALID_START)) == "invalid_start"


def test_catalogue_settings_reach_the_planner_and_survive_clear(small_house):
    from fbnt_ompl.ompl.planners.base import ompl_settings
    from fbnt_ompl.ompl.registry import PLANNER_SETTINGS
    from fbnt_ompl.ompl.scene import PlannerSpec

    session = PlanSession(small_house, R, "rrtconnect")
    from fbnt_ompl.ompl import og

    assert PLANNER_SETTINGS["aitstar"]["samples_per_batch"] != ompl_settings(og.AITstar(session.scene.si))["samples_per_batch"]
    planner = PlannerSpec("aitstar").build(session.scene)
    for _ in range(2):  # a new planner is made at clear(): it keeps the values
        assert ompl_settings(planner.inner)["samples_per_batch"] == PLANNER_SETTINGS["aitstar"]["samples_per_batch"]
        assert planner.settings()["samples_per_batch"] == PLANNER_SETTINGS["aitstar"]["samples_per_batch"]
        planner.clear()


def test_the_first_querys_set_up_is_done_before_its_clock_starts(small_house, queries, monkeypatch):
    """A planner's one-time set-up (a field planner's warm-up compiles its kernels on a fresh install: seconds) is not
    counted in the first query's time, as ompl.tools.Benchmark sets planners up before timing them."""
    from fbnt_ompl.ompl.planners import sampling

    session = PlanSession(small_house, R, "rrtconnect")
    events = []
    setup = type(session.planner).setup
    monkeypatch.setattr(type(session.planner), "setup", lambda self: (events.append("setup"), setup(self))[1])
    clock = sampling.time.perf_counter
    monkeypatch.setattr(sampling.time, "perf_counter", lambda: (events.append("clock"), clock())[1])
    q = queries[0]
    assert session.solve(q[:2], q[2:], 5.0)["valid"]
    assert events.index("setup") < events.index("clock"), events
