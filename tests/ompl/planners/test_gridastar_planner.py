"""The grid A* baseline through OMPL: valid paths on small_house, its costmap built once and kept, 3D, refusals,
and its build time in a benchmark's summary."""

from __future__ import annotations

import numpy as np
import pytest

import fbnt_ompl.core.gridastar as gridastar
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.queries import sample_queries
from fbnt_ompl.core.world import GridWorld
from fbnt_ompl.ompl.planners.gridastar import GridAStarPlanner
from fbnt_ompl.ompl.session import PlanSession

R = 0.2


def test_solves_seeded_queries_validly_and_keeps_its_costmap(small_house):
    session = PlanSession(small_house, R, "gridastar")
    planner = session.planner
    assert isinstance(planner, GridAStarPlanner)
    costmap = planner.costmap
    for q in sample_queries(small_house, R, 15, seed=11):
        rec = session.solve(q[:2], q[2:], 5.0)
        assert rec["status"] == "exact" and rec["valid"], rec.get("reason")
    session.ss.clear()
    assert planner.costmap is costmap  # a costmap is built once per map, not per query or clear()
    settings = planner.settings()
    assert settings["speed_model"] == "tsdf" and float(settings["build_s"]) > 0
    assert float(settings["resolution"]) <= R / 2


def test_unit_speed_paths_are_shorter_and_tsdf_paths_faster(small_house):
    from fbnt_ompl.evaluate.quality import path_time
    from fbnt_ompl.field.config import SpeedConfig

    tsdf, unit = PlanSession(small_house, R, "gridastar"), PlanSession(small_house, R, "gridastar", speed_model="unit")
    q = sample_queries(small_house, R, 6, seed=3)
    a = [tsdf.solve(r[:2], r[2:], 5.0) for r in q]
    b = [unit.solve(r[:2], r[2:], 5.0) for r in q]
    assert all(x["valid"] and y["valid"] for x, y in zip(a, b))
    assert sum(y["length"] for y in b) < sum(x["length"] for x in a)
    speed = SpeedConfig()
    assert sum(path_time(small_house, R, speed, np.asarray(x["path"])) for x in a) < \
        sum(path_time(small_house, R, speed, np.asarray(y["path"])) for y in b)


def test_3d_map():
    occ = np.zeros((24, 24, 24), bool)
    occ[11:13, :, :] = True
    occ[11:13, 8:16, 8:16] = False  # a window in a wall across the box
    world = GridWorld(occ, 0.1, np.zeros(3), name="box3d")
    session = PlanSession(world, R, "gridastar")
    rec = session.solve(np.array([0.5, 1.2, 1.2]), np.array([2.0, 1.2, 1.2]), 5.0)
    assert rec["status"] == "exact" and rec["valid"]


def test_a_goal_it_cannot_reach_is_infeasible_and_an_oversize_grid_refused(monkeypatch):
    occ = np.zeros((60, 40), bool)
    occ[28:32, :] = True
    world = GridWorld(occ, 0.05, np.zeros(2), name="split")
    rec = PlanSession(world, R, "gridastar").solve(np.array([0.5, 1.0]), np.array([2.5, 1.0]), 5.0)
    assert rec["status"] == "infeasible" and not rec["valid"]
    monkeypatch.setattr(gridastar, "MAX_CELLS", 100)
    with pytest.raises(InputError, match="gridastar: the planning grid of split has"):
        PlanSession(world, R, "gridastar")


def test_bench_reports_the_costmap_build(small_house, tmp_path):
    from fbnt_ompl.bench.suite import parse_specs, run_suite

    q = sample_queries(small_house, R, 3, seed=5)
    res = run_suite(small_house, R, parse_specs("gridastar,gridastar+refine"), q, 5.0, str(tmp_path), progress=False)
    extra = res["summary"]["extra"]
    # one costmap per map: the refined variant searches the same one and reports the same build
    assert extra["gridastar costmap build [s]"] == extra["gridastar+refine costmap build [s]"] > 0
    for key in ("gridastar", "gridastar+refine"):
        s = res["summary"]["planners"][key]
        assert s["n_success"] == 3 and s["n_invalid"] == 0
