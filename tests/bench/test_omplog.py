"""OMPL benchmark logs -> SQLite in the schema of OMPL's ``ompl_benchmark_statistics.py``."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

from fbnt_ompl.ompl import og, ot
from fbnt_ompl.bench.omplog import LogFormatError, format_log, logs_to_db, merge_experiments, parse_log, parse_log_text
from fbnt_ompl.ompl.setup import make_simple_setup, to_state
from fbnt_ompl.core.world import GridWorld

# the statistics script's fixed columns (ompl/py-bindings/ompl/_benchmark_statistics.py, readBenchmarkLog)
EXPERIMENT_COLUMNS = ["id", "name", "totaltime", "timelimit", "memorylimit", "runcount", "version", "hostname",
                      "cpuinfo", "date", "seed", "setup"]
PLANNER_COLUMNS = ["id", "name", "settings"]
ENUM_COLUMNS = ["name", "value", "description"]
RUN_COLUMNS = ["id", "experimentid", "plannerid"]
PROGRESS_COLUMNS = ["runid", "time"]

HANDWRITTEN = """OMPL version 1.7.0
Experiment handmade
2 experiment properties
robot radius REAL = 0.1
map-name STRING = wall
Running on testhost
Starting at 2026-12-12 10:00:00
<<<|
setup line 1
setup line 2
|>>>
42 is the random seed
1.5 seconds per run
1000 MB per run
2 runs per planner
0.25 seconds spent to collect the data
1 enum type
status|Unknown status|Invalid start|Invalid goal|Unrecognized goal type|Timeout|Approximate solution|Exact solution|Crash
2 planners
geometric_A
1 common properties
range = 0.5
3 properties for each run
solution length REAL
solved BOOLEAN
time REAL
2 runs
3.5; 1; 0.01; 
; 0; inf; 
2 progress properties for each run
best cost REAL
time REAL
2 runs
nan,0.05,;4.0,0.1,;
3.5,0.05,;
.
geometric_B
0 common properties
1 properties for each run
time REAL
1 runs
0.2; 
.
"""


def columns(con, table):
    return [(r[1], r[2]) for r in con.execute(f"PRAGMA table_info({table})")]


def names(con, table):
    return [c for c, _ in columns(con, table)]


def test_parse_handwritten_log(tmp_path):
    exp = parse_log_text(HANDWRITTEN)
    assert (exp.name, exp.library, exp.version, exp.hostname) == ("handmade", "OMPL", "1.7.0", "testhost")
    assert exp.properties == [("robot radius REAL", "0.1"), ("map-name STRING", "wall")]
    assert exp.setup == "setup line 1\nsetup line 2\n" and exp.cpuinfo is None
    assert (exp.seed, exp.time_limit, exp.memory_limit, exp.run_count, exp.total_time) == ("42", 1.5, 1000, 2, 0.25)
    assert exp.enums[0][0] == "status" and exp.enums[0][1][7] == "Crash"
    a, b = exp.planners
    assert a.common == [("range", "0.5")] and a.properties == ["solution length REAL", "solved BOOLEAN", "time REAL"]
    assert a.runs == [["3.5", "1", "0.01"], ["", "0", "inf"]]
    assert a.progress_properties == ["best cost REAL", "time REAL"]
    assert a.progress == [[["nan", "0.05"], ["4.0", "0.1"]], [["3.5", "0.05"]]]
    assert b.progress is None and b.runs == [["0.2"]]
    assert parse_log_text(format_log(exp)) == exp


def test_handwritten_log_to_db(tmp_path):
    log = tmp_path / "a.log"
    log.write_text(HANDWRITTEN)
    db = logs_to_db(tmp_path / "bench.db", [log])
    con = sqlite3.connect(db)
    try:
        assert names(con, "experiments") == EXPERIMENT_COLUMNS + ["map_name", "robotradius"]
        assert names(con, "plannerConfigs") == PLANNER_COLUMNS
        assert names(con, "enums") == ENUM_COLUMNS
        assert names(con, "runs") == RUN_COLUMNS + ["solution_length", "solved", "time"]
        assert names(con, "progress") == PROGRESS_COLUMNS + ["best_cost"]
        assert dict(columns(con, "runs"))["solution_length"] == "REAL"
        exp = con.execute("SELECT name, version, seed, timelimit, runcount, robotradius, map_name, setup "
                          "FROM experiments").fetchone()
        assert exp == ("handmade", "OMPL 1.7.0", "42", 1.5, 2, 0.1, "wall", "setup line 1\nsetup line 2\n")
        assert con.execute("SELECT name, settings FROM plannerConfigs ORDER BY id").fetchall() == [
            ("geometric_A", "range = 0.5\n;"), ("geometric_B", "")]
        runs = con.execute("SELECT plannerid, solution_length, solved, time FROM runs ORDER BY id").fetchall()
        assert runs == [(1, 3.5, 1, 0.01), (1, None, 0, None), (2, None, None, 0.2)]
        prog = con.execute("SELECT runid, time, best_cost FROM progress ORDER BY runid, time").fetchall()
        assert prog == [(1, 0.05, None), (1, 0.1, 4.0), (2, 0.05, 3.5)]
        assert con.execute("SELECT COUNT(*) FROM enums").fetchone()[0] == 8
        views = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='view'")}
        assert views == {"bestPlannerConfigs", "bestPlannerConfigsPerExperiment"}
        con.execute("SELECT * FROM bestPlannerConfigs").fetchall()
    finally:
        con.close()


def test_append_and_atomic(tmp_path):
    log = tmp_path / "a.log"
    log.write_text(HANDWRITTEN)
    db = tmp_path / "bench.db"
    logs_to_db(db, [log])
    logs_to_db(db, [log], append=True)
    con = sqlite3.connect(db)
    assert con.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 2
    assert con.execute("SELECT COUNT(*) FROM plannerConfigs").fetchone()[0] == 2  # same name + settings: reused
    assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 6
    con.close()
    before = db.read_bytes()
    bad = tmp_path / "bad.log"
    bad.write_text(HANDWRITTEN.replace("2 runs per planner\n", "").replace("0.25 seconds spent", "x seconds spent"))
    with pytest.raises(LogFormatError):
        logs_to_db(db, [log, bad])
    assert db.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.log", "bad.log", "bench.db"]
    with pytest.raises(LogFormatError, match="not found"):
        parse_log(tmp_path / "missing.log")


def test_real_benchmark_log(tmp_path):
    occ = np.zeros((30, 20), bool)
    occ[14:16, 0:14] = True
    world = GridWorld(occupied=occ, resolution=0.1, origin=np.zeros(2), name="t")
    ss = make_simple_setup(world, 0.1)  # any OMPL random stream: both planners solve this query within 2 s
    si = ss.getSpaceInformation()
    space = ss.getStateSpace()
    ss.setStartAndGoalStates(to_state(space, [0.5, 0.5]), to_state(space, [2.5, 0.5]))
    bench = ot.Benchmark(ss, "real")
    bench.addExperimentParameter("query", "INTEGER", "0")
    planners = [og.RRTConnect(si), og.PRM(si)]  # PRM reports progress properties
    for p in planners:
        bench.addPlanner(p)
    bench.benchmark(ot.Benchmark.Request(2.0, 10000.0, 2, 0.05, False, False, False))  # even on a loaded machine
    log = tmp_path / "real.log"
    assert bench.saveResultsToFile(str(log))
    exp = parse_log(log)
    assert format_log(exp) == log.read_text()  # byte-exact round trip of OMPL's own output
    assert exp.cpuinfo is not None and exp.run_count == 2 and [len(p.runs) for p in exp.planners] == [2, 2]
    db = logs_to_db(tmp_path / "real.db", [log])
    con = sqlite3.connect(db)
    try:
        tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        assert {"experiments", "plannerConfigs", "enums", "runs", "progress"} <= tables
        assert names(con, "experiments") == EXPERIMENT_COLUMNS + ["query"]
        run_cols = names(con, "runs")
        assert run_cols[:3] == RUN_COLUMNS
        assert {"time", "memory", "status", "solved", "solution_length", "graph_states", "best_cost"} <= set(run_cols)
        assert names(con, "progress")[:2] == PROGRESS_COLUMNS and "best_cost" in names(con, "progress")
        assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 4
        assert con.execute("SELECT COUNT(*) FROM progress").fetchone()[0] > 0
        assert con.execute("SELECT SUM(solved) FROM runs").fetchone()[0] == 4
        assert con.execute("SELECT description FROM enums WHERE name='status' AND value=6").fetchone()[0] == \
            "Exact solution"
    finally:
        con.close()


def test_merge_experiments_pools_the_runs_of_each_planner(tmp_path):
    """The per-map experiment: every run of every query experiment under one name, properties matched by name."""
    a = parse_log_text(HANDWRITTEN)
    b = parse_log_text(HANDWRITTEN.replace("Experiment handmade", "Experiment other")
                       .replace("3 properties for each run\nsolution length REAL\nsolved BOOLEAN\ntime REAL\n2 runs\n"
                                "3.5; 1; 0.01; \n; 0; inf; \n",
                                "2 properties for each run\ntime REAL\nvalid BOOLEAN\n1 runs\n0.5; 1; \n")
                       .replace("2 runs\nnan,0.05,;4.0,0.1,;\n3.5,0.05,;\n", "1 runs\n2.0,0.2,;\n"))
    m = merge_experiments("wall", [a, b], [("map STRING", "wall")])
    assert m.name == "wall" and m.properties == [("map STRING", "wall")]
    pa = m.planners[0]
    assert pa.name == "geometric_A" and pa.properties == ["solution length REAL", "solved BOOLEAN", "time REAL",
                                                          "valid BOOLEAN"]
    assert pa.runs == [["3.5", "1", "0.01", ""], ["", "0", "inf", ""], ["", "", "0.5", "1"]]
    assert len(pa.progress) == 3 and pa.progress[2] == [["2.0", "0.2"]]
    assert [len(p.runs) for p in m.planners] == [3, 2] and m.run_count == 3
    again = parse_log_text(format_log(m))  # the merged log is a valid OMPL log, and it goes into a database
    assert [len(p.runs) for p in again.planners] == [3, 2]
    db = logs_to_db(tmp_path / "map.db", [m])
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 1
        assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 5
