"""The fast-marching baseline: near-optimal on Moving AI room-32-32-4, valid on small_house, honours time limits.

Every test builds its own session (FMM is deterministic: no test depends on OMPL's random stream).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from fbnt_ompl.ompl import ob
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.maps.movingai import load_scenarios
from fbnt_ompl.ompl.setup import to_state
from fbnt_ompl.core.paths import rdp
from fbnt_ompl.ompl.planners.fmm import FMMPlanner, travel_time
from fbnt_ompl.ompl.session import PlanSession
from fbnt_ompl.core.queries import sample_queries
from fbnt_ompl.core.world import GridWorld


@pytest.fixture(scope="module")
def room_session(room32):
    return PlanSession(room32, 0.3, "fmm", speed_model="unit")


def test_room32_every_4th_scenario_near_optimal(room32, room_session, scen32):
    """Any-angle FMM paths are at most as long as the 8-connected optimum (+1%), and not much shorter."""
    scenarios = [s for s in load_scenarios(scen32, room32)[::4] if s.optimal_length > 0]
    assert len(scenarios) > 80
    ratios = []
    for k, s in enumerate(scenarios):
        rec = room_session.solve(s.start, s.goal, 10.0)
        assert rec["status"] == "exact", (k, rec["status"])
        assert rec["valid"], (k, rec.get("reason"))
        ratios.append(rec["length"] / s.optimal_length)
    ratios = np.array(ratios)
    assert ratios.min() >= 0.90, ratios.min()
    assert ratios.max() <= 1.01, ratios.max()
    assert np.median(ratios) < 1.0  # cutting corners: most paths are strictly shorter than the grid optimum


def test_room32_planner_settings(room32):
    session = PlanSession(room32, 0.3, "fmm", speed_model="unit")
    p = session.planner
    assert isinstance(p, FMMPlanner)
    assert p.grid.occupied.shape == (224, 224)  # 1 m cells refined 7x: at most half the 0.3 m radius
    assert p.step == pytest.approx(0.5 / 7)
    assert np.all(p.speed == 1.0)
    assert p.last_time_field is None
    q = sample_queries(room32, 0.3, 1, seed=0)[0]
    rec = session.solve(q[:2], q[2:], 10.0)
    assert rec["status"] == "exact" and rec["valid"]
    assert p.last_time_field is not None and p.last_time_field.shape == (224, 224)


def test_small_house_tsdf_speed(small_house):
    session = PlanSession(small_house, 0.2, "fmm")  # default speed model: tsdf
    assert session.planner.speed_model == "tsdf"
    speed = session.planner.speed
    assert speed.max() <= 1.0 + 1e-9 and speed.min() >= 0
    queries = sample_queries(small_house, 0.2, 4, seed=77)
    for q in queries:
        rec = session.solve(q[:2], q[2:], 10.0)
        assert rec["status"] == "exact", rec["status"]
        assert rec["valid"], rec.get("reason")
        assert rec["min_clearance"] > 0


TINY_LIMIT_S = 1e-3
TINY_SLACK_S = 0.05
"""A solve refused on its estimate returns within the limit plus this (the whole session call, on a 2-core
machine shared with other work). That it never started the travel time (25-40 ms on small_house here) is
checked directly."""


def test_tiny_time_limit_returns_timeout_before_marching(small_house):
    """1 ms is far below the estimate for small_house (250k cells): 'timeout' at once, no travel time computed."""
    session = PlanSession(small_house, 0.2, "fmm")
    planner = session.planner
    assert planner.estimate_seconds() > 10 * TINY_LIMIT_S
    q = sample_queries(small_house, 0.2, 1, seed=78)[0]
    t0 = time.perf_counter()
    rec = session.solve(q[:2], q[2:], TINY_LIMIT_S)
    wall = time.perf_counter() - t0
    assert rec["status"] == "timeout"
    assert rec["path"] == [] and not rec["valid"] and rec["length"] == 0.0
    assert planner.last_time_field is None  # refused before the travel-time solve
    assert planner.time_limit == TINY_LIMIT_S  # plan_query handed the planner its limit
    assert wall < TINY_LIMIT_S + TINY_SLACK_S, wall
    # the same session still solves the query afterwards
    again = session.solve(q[:2], q[2:], 10.0)
    assert again["status"] == "exact" and again["valid"]


def test_estimate_from_grid_size_decides_and_learns(room32):
    session = PlanSession(room32, 0.3, "fmm", speed_model="unit")
    planner = session.planner
    cells = 224 * 224
    assert planner.estimate_seconds() == pytest.approx(planner.seconds_per_cell * cells)
    q = sample_queries(room32, 0.3, 1, seed=0)[0]
    a, b = q[:2], q[2:]
    planner.seconds_per_cell = 1e-3  # 50 s for this grid: more than the 10 s allowed
    rec = session.solve(a, b, 10.0)
    assert rec["status"] == "timeout" and planner.last_time_field is None
    assert rec["time_s"] < 1.0
    planner.seconds_per_cell = 0.0
    rec = session.solve(a, b, 10.0)
    assert rec["status"] == "exact" and rec["valid"]
    # the new rate is half the measured one (mean with 0): the measured part is part of the whole solve
    assert 0 < 2 * planner.estimate_seconds() < rec["time_s"]


@pytest.mark.parametrize("fire_at", [1, 2, 6])
def test_polls_the_termination_condition(room32, fire_at, counting_condition):
    """Without a time limit only the condition stops it: polled before and after the travel time and during the
    descent, and the solve ends at the first poll that says stop (one more poll decides the status)."""
    session = PlanSession(room32, 0.3, "fmm", speed_model="unit")
    planner = session.planner
    assert planner.time_limit is None
    ss = session.ss
    space = ss.getStateSpace()
    q = sample_queries(room32, 0.3, 1, seed=0)[0]  # 34 m apart: about 480 descent steps
    ss.setStartAndGoalStates(to_state(space, q[:2]), to_state(space, q[2:]))
    cond = counting_condition(fire_at)
    status = ss.solve(cond.ptc)
    assert status.getStatus() == ob.PlannerStatus.TIMEOUT
    assert cond.calls in (fire_at, fire_at + 1), cond.calls
    assert (planner.last_time_field is None) == (fire_at == 1)  # the first poll comes before the travel time
    free_run = counting_condition(10**9)
    ss.clear()
    assert ss.solve(free_run.ptc).getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    assert free_run.calls > 6  # the 6th poll above falls inside the descent


def test_invalid_start_goal_and_bad_speed_model(room32):
    with pytest.raises(InputError, match="speed model"):
        PlanSession(room32, 0.3, "fmm", speed_model="fast")
    session = PlanSession(room32, 0.3, "fmm", speed_model="unit")
    wall = np.array([0.5, 31.5])  # map row 0 col 0 is '@'
    free = sample_queries(room32, 0.3, 1, seed=0)[0][:2]
    rec = session.solve(wall, free, 5.0)
    assert rec["status"] == "invalid_start" and not rec["valid"]
    rec = session.solve(free, wall, 5.0)
    assert rec["status"] == "invalid_goal" and not rec["valid"]
    assert session.planner.last_time_field is None


def test_travel_time_unit_speed_is_distance():
    """In an empty box with unit speed the arrival time is the Euclidean distance (minus the goal disc)."""
    w = GridWorld(np.zeros((60, 60), bool), 0.1, np.zeros(2))
    goal = np.array([3.0, 3.0])
    t = travel_time(w, goal, np.ones((60, 60)), np.zeros((60, 60), bool))
    d = np.linalg.norm(w.cell_centres() - goal, axis=-1) - 0.75 * 0.1
    inside = d > 0
    np.testing.assert_allclose(t[inside], d[inside], atol=0.05)
    assert np.all(t[~inside] == 0)
    blocked = np.zeros((60, 60), bool)
    blocked[:, 45:] = True
    t2 = travel_time(w, goal, np.ones((60, 60)), blocked)
    assert np.all(np.isinf(t2[:, 45:])) and np.all(np.isfinite(t2[:, :45]))


def test_rdp_simplification_of_descent_paths():
    """FMM thins its descent path with RDP: a noisy line becomes its two ends, corners stay."""
    rng = np.random.default_rng(0)
    line = np.stack([np.linspace(0, 1, 50), np.zeros(50)], axis=1) + rng.normal(scale=1e-4, size=(50, 2))
    out = rdp(line, 0.01)
    assert len(out) == 2
    np.testing.assert_array_equal(out[[0, -1]], line[[0, -1]])
    corner = np.array([[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]], float)
    np.testing.assert_array_equal(rdp(corner, 0.01), corner[[0, 2, 4]])
