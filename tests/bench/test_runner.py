"""The benchmark runner: a tiny seeded benchmark on a synthetic map (C++ and Python planners, crashes)."""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pytest

from fbnt_ompl.ompl import ob, og
from fbnt_ompl.bench.omplog import parse_log
from fbnt_ompl.ompl.records import STATUS_CRASH
from fbnt_ompl.bench.runner import run_benchmark
from fbnt_ompl.core.validate import Validator
from fbnt_ompl.core.world import GridWorld

RADIUS = 0.1
TIME_LIMIT = 1.0


def small_world() -> GridWorld:
    """4 m x 3 m, a wall at x in [1.8, 2.2) m from y = 0 to 2 m (free above it)."""
    occ = np.zeros((40, 30), bool)
    occ[18:22, 0:20] = True
    return GridWorld(occupied=occ, resolution=0.1, origin=np.zeros(2), name="wall")


QUERIES = np.array([
    [0.5, 2.5, 3.5, 2.5],  # straight line is free
    [0.5, 0.5, 3.5, 0.5],  # straight line crosses the wall
    [0.5, 1.0, 1.0, 2.5],  # straight line is free
])


class StraightLine(ob.Planner):
    """Returns the straight start-goal segment as an exact solution without checking it."""

    def __init__(self, si, name="StraightLine"):
        super().__init__(si, name)
        self._si = si
        self.repaired = False
        self.solves = 0
        self.clears = 0

    def solve(self, ptc):  # noqa: D102 (OMPL API)
        try:
            self.solves += 1
            pdef = self.getProblemDefinition()
            path = og.PathGeometric(self._si, pdef.getStartState(0), pdef.getGoal().getState())
            pdef.addSolutionPath(path, False, 0.0, self.getName())
            self.repaired = self.solves == 2  # pretend the second query needed a repair
            return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)
        except Exception:  # noqa: BLE001
            return ob.PlannerStatus(ob.PlannerStatus.CRASH)

    def clear(self):  # noqa: D102
        self.clears += 1
        super().clear()

    def getPlannerData(self, data):  # noqa: N802, D102
        super().getPlannerData(data)
        data.properties["repaired"] = "1" if self.repaired else "0"  # untyped, as the FBNT planner does
        data.properties["solve-steps"] = "12"


class StraightLineAttr(StraightLine):
    """Reports ``repaired`` only as an attribute (no planner data)."""

    def getPlannerData(self, data):  # noqa: N802, D102
        ob.Planner.getPlannerData(self, data)


class CaughtCrash(ob.Planner):
    """Raises inside solve, catches it and reports CRASH (how project planners behave)."""

    def __init__(self, si, name="CaughtCrash"):
        super().__init__(si, name)

    def solve(self, ptc):  # noqa: D102
        try:
            raise RuntimeError("planner bug")
        except RuntimeError:
            return ob.PlannerStatus(ob.PlannerStatus.CRASH)


class UncaughtCrash(ob.Planner):
    """Lets its exception escape solve: ot.Benchmark aborts, the runner must record it and go on."""

    def __init__(self, si, name="UncaughtCrash"):
        super().__init__(si, name)

    def solve(self, ptc):  # noqa: D102
        raise ValueError("escaped from solve")


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    world = small_world()
    calls = {}

    def counted(key, make):
        def factory(si):
            calls[key] = calls.get(key, 0) + 1
            return make(si)
        return factory

    planners = {
        "RRTConnect": counted("RRTConnect", og.RRTConnect),
        "StraightLine": counted("StraightLine", StraightLine),
        "StraightLineAttr": counted("StraightLineAttr", lambda si: StraightLineAttr(si, "StraightLineAttr")),
        "UncaughtCrash": counted("UncaughtCrash", UncaughtCrash),
        "PRM": counted("PRM", og.PRM),
        "CaughtCrash": counted("CaughtCrash", CaughtCrash),
    }
    out = tmp_path_factory.mktemp("bench")
    # OMPL takes a seed only before its first random number, i.e. once per process: the assertions below hold
    # for any random stream (RRTConnect and PRM solve these three queries well within the limit)
    res = run_benchmark(world, RADIUS, planners, QUERIES, TIME_LIMIT, out, seed=7, progress=False,
                        extra_info={"LazyPRM roadmap time [s]": 1.25, "FBNT": {"training time [s]": 60.0}})
    return world, out, res, calls


def test_outputs_exist(bench):
    _, out, res, calls = bench
    for name in ["benchmark.db", "summary.json", "summary.md", "runs.json", "plots/time.png", "plots/length.png"]:
        assert (out / name).is_file(), name
    assert sorted(p.name for p in (out / "logs").glob("*.log")) == [f"query_{i:03d}.log" for i in range(3)]
    assert not list((out / "logs").glob(".*")), "temporary files left behind"
    assert "query_plot" in res["files"]
    assert calls == {k: 1 for k in calls}, "each planner is built once and reused"
    # ot.Benchmark calls clear() before each run and after each planner's last run: 2 per query here
    assert res["instances"]["StraightLine"].clears == 2 * len(QUERIES)


def test_logs_have_one_experiment_per_query(bench):
    _, out, _, _ = bench
    for i in range(3):
        exp = parse_log(out / "logs" / f"query_{i:03d}.log")
        assert exp.name == f"query_{i:03d}"
        assert [p.name for p in exp.planners] == ["geometric_RRTConnect", "geometric_StraightLine",
                                                  "geometric_StraightLineAttr", "geometric_UncaughtCrash",
                                                  "geometric_PRM", "geometric_CaughtCrash"]
        assert all(len(p.runs) == 1 for p in exp.planners)
        props = dict(exp.properties)
        assert props["query INTEGER"] == str(i)
        for p in exp.planners:
            run = p.run_dicts()[0]
            assert {"valid BOOLEAN", "success BOOLEAN", "repaired BOOLEAN", "status ENUM", "time REAL"} <= set(run)
            if p.name.endswith("Crash"):
                assert run["status ENUM"] == str(STATUS_CRASH)
            else:
                assert {"path_len REAL", "min_clearance REAL", "turning REAL"} <= set(run)
        assert exp.planners[4].progress_properties, "PRM reports planner progress"
        straight = exp.planners[1].run_dicts()[0]
        assert "repaired" not in straight and "solve_steps REAL" in straight, "untyped planner data renamed"
        assert straight["repaired BOOLEAN"] == ("1" if i == 1 else "0")


def test_success_rates_agree_with_validator(bench):
    world, out, res, _ = bench
    runs = json.loads((out / "runs.json").read_text())
    assert len(runs) == 3 * 6
    val = Validator(world, RADIUS)
    summary = json.loads((out / "summary.json").read_text())
    for name, stats in summary["planners"].items():
        mine = [r for r in runs if r["planner"] == name]
        ok = 0
        for r in mine:
            q = QUERIES[r["query"]]
            valid = r["path"] is not None and val(np.array(r["path"]), q[:2], q[2:]).valid
            assert valid == r["valid"], (name, r["query"])
            ok += bool(r["exact"] and valid)
        assert stats["n_success"] == ok
        assert stats["success_rate"] == pytest.approx(ok / 3)
    p = summary["planners"]
    assert p["StraightLine"]["n_success"] == 2 and p["StraightLine"]["n_invalid"] == 1
    assert p["StraightLine"]["n_repaired"] == 1 and p["StraightLineAttr"]["n_repaired"] == 1
    assert [r["repaired"] for r in runs if r["planner"] == "StraightLineAttr"] == [False, True, False]
    assert p["RRTConnect"]["n_success"] == 3 and p["PRM"]["n_success"] == 3
    assert p["CaughtCrash"]["n_crash"] == 3 and p["CaughtCrash"]["n_success"] == 0
    assert p["UncaughtCrash"]["n_crash"] == 3 and p["UncaughtCrash"]["n_success"] == 0
    assert len(summary["errors"]) == 3 and all("escaped from solve" in e for e in summary["errors"])
    # the straight line is the shortest path on the free queries
    sl = {r["query"]: r["path_len"] for r in runs if r["planner"] == "StraightLine"}
    for r in runs:
        if r["planner"] in ("RRTConnect", "PRM") and r["query"] != 1:
            assert r["path_len"] >= sl[r["query"]] - 1e-9
    assert p["RRTConnect"]["time"]["mean"] is not None and p["RRTConnect"]["length"]["std"] is not None
    assert summary["extra"]["LazyPRM roadmap time [s]"] == 1.25


def test_db_agrees_with_summary(bench):
    _, out, _, _ = bench
    summary = json.loads((out / "summary.json").read_text())
    con = sqlite3.connect(out / "benchmark.db")
    try:
        tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        assert {"experiments", "plannerConfigs", "enums", "runs", "progress"} <= tables
        cols = [r[1] for r in con.execute("PRAGMA table_info(runs)")]
        assert cols[:3] == ["id", "experimentid", "plannerid"]
        assert {"time", "status", "solved", "valid", "success", "min_clearance", "path_len", "turning",
                "repaired"} <= set(cols)
        assert con.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 3
        assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 18
        rows = con.execute("SELECT plannerConfigs.name, SUM(runs.success), SUM(runs.status = 7) FROM runs "
                           "JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid GROUP BY plannerConfigs.name")
        for name, n_success, n_crash in rows:
            s = summary["planners"][name.removeprefix("geometric_")]
            assert (n_success, n_crash) == (s["n_success"], s["n_crash"])
    finally:
        con.close()


def test_summary_markdown(bench):
    _, out, _, _ = bench
    md = (out / "summary.md").read_text()
    for name in ["RRTConnect", "StraightLine", "PRM", "CaughtCrash", "UncaughtCrash", "LazyPRM roadmap time [s]",
                 "FBNT / training time [s]"]:
        assert name in md
    assert "| StraightLine | 2/3 | 66.7% |" in md
