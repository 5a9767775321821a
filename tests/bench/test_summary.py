"""Benchmark statistics on hand-made records with hand-computed numbers, the over-time rule, and FMM at 1 ms."""

from __future__ import annotations

import math
import time

import pytest

from fbnt_ompl.ompl import ob
from fbnt_ompl.ompl.records import (OVER_TIME_FACTOR, OVER_TIME_SLACK_S, STATUS_CRASH, STATUS_TIMEOUT, RunRecord,
                                     common_queries, is_over_time, over_time_threshold, bench_statistics, summary_markdown)
from fbnt_ompl.bench.runner import run_benchmark
from fbnt_ompl.ompl.planners.fmm import SECONDS_PER_CELL, FMMPlanner
from fbnt_ompl.core.queries import sample_queries

EXACT, APPROX = 6, 5


def _ok(q, planner, t, length, clearance=0.2, turning=0.5, repaired=False):
    return RunRecord(query=q, planner=planner, status=EXACT, time=t, exact=True, valid=True, success=True,
                     path_len=length, min_clearance=clearance, turning=turning, repaired=repaired)


RECORDS = [
    # A: two successes, one exact path the validator rejects, one timeout that ran 1.2 s
    _ok(0, "A", 0.2, 5.0, clearance=0.3, turning=1.0),
    _ok(1, "A", 0.4, 6.0, clearance=0.1, turning=0.5),
    RunRecord(query=2, planner="A", status=EXACT, time=0.5, exact=True, valid=False, path_len=4.0),
    RunRecord(query=3, planner="A", status=STATUS_TIMEOUT, time=1.2),
    # B: a success just under the over-time threshold (1.105 s), an approximate path, a crash without a time,
    # and a repaired success
    _ok(0, "B", 1.104, 5.5),
    RunRecord(query=1, planner="B", status=APPROX, time=1.0, approximate=True, path_len=3.0),
    RunRecord(query=2, planner="B", status=STATUS_CRASH, time=math.nan, crashed=True),
    _ok(3, "B", 0.1, 7.0, repaired=True),
    # C: never solves, every run a timeout of 2 s
    *[RunRecord(query=q, planner="C", status=STATUS_TIMEOUT, time=2.0) for q in range(4)],
]
PLANNERS = ["A", "B", "C"]


def test_over_time_rule_is_relative():
    assert (OVER_TIME_FACTOR, OVER_TIME_SLACK_S) == (1.1, 0.005)
    assert over_time_threshold(1.0) == pytest.approx(1.105)
    assert over_time_threshold(10.0) == pytest.approx(11.005)
    assert over_time_threshold(0.001) == pytest.approx(0.0061)
    assert not is_over_time(11.0, 10.0) and is_over_time(11.01, 10.0)
    # the case: FMM's 52 ms runs at a 1 ms limit are over time (a fixed 0.15 s slack let them pass)
    assert is_over_time(0.052, 0.001) and not is_over_time(0.006, 0.001)
    assert not is_over_time(math.nan, 0.001) and not is_over_time(math.inf, 0.001)


def test_summarize_hand_made_records():
    assert common_queries(RECORDS, PLANNERS, 4) == {0}  # C solved nothing and does not empty it
    s = bench_statistics(RECORDS, PLANNERS, 4, time_limit=1.0)
    a, b, c = s["A"], s["B"], s["C"]
    counts = ("n_runs", "n_success", "n_exact", "n_approximate", "n_invalid", "n_crash", "n_timeout", "n_over_time",
              "n_repaired")
    assert [a[k] for k in counts] == [4, 2, 3, 0, 1, 0, 1, 1, 0]
    assert [b[k] for k in counts] == [4, 2, 2, 1, 0, 1, 0, 0, 1]
    assert [c[k] for k in counts] == [4, 0, 0, 0, 0, 0, 4, 4, 0]
    assert (a["success_rate"], b["success_rate"], c["success_rate"]) == (0.5, 0.5, 0.0)
    assert a["time"] == pytest.approx({"mean": 0.3, "std": 0.1, "median": 0.3, "min": 0.2, "max": 0.4})
    assert a["time_all"] == pytest.approx({"mean": 0.575, "std": math.sqrt(0.141875), "median": 0.45, "min": 0.2,
                                           "max": 1.2})
    assert a["length"] == pytest.approx({"mean": 5.5, "std": 0.5, "median": 5.5, "min": 5.0, "max": 6.0})
    assert a["length_common"] == pytest.approx({"mean": 5.0, "std": 0.0, "median": 5.0, "min": 5.0, "max": 5.0})
    assert a["clearance"]["mean"] == pytest.approx(0.2) and a["turning"]["mean"] == pytest.approx(0.75)
    assert b["time"] == pytest.approx({"mean": 0.602, "std": 0.502, "median": 0.602, "min": 0.1, "max": 1.104})
    assert b["time_all"]["mean"] == pytest.approx((1.104 + 1.0 + 0.1) / 3)  # the crash's NaN is left out
    assert b["length"]["mean"] == pytest.approx(6.25) and b["length_common"]["mean"] == pytest.approx(5.5)
    assert c["time"] == {"mean": None, "std": None, "median": None, "min": None, "max": None}
    assert c["length_common"]["mean"] is None and c["time_all"]["mean"] == pytest.approx(2.0)
    # the rule's parameters are arguments: a flat 1 x limit + 0.1 s puts B's 1.104 s success over time
    assert bench_statistics(RECORDS, PLANNERS, 4, 1.0, over_time_factor=1.0, over_time_slack=0.1)["B"]["n_over_time"] == 1


def test_summary_markdown_rows():
    stats = bench_statistics(RECORDS, PLANNERS, 4, time_limit=1.0)
    summary = {"config": {"map": "m", "n_queries": 4, "robot_radius": 0.2, "time_limit": 1.0, "seed": 0},
               "planners": stats, "n_queries_solved_by_all": 1, "extra": {}, "errors": []}
    md = summary_markdown(summary)
    assert "runs longer than 1.1 x the limit + 0.005 s (1.105 s)" in md
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]] for line in md.splitlines()
            if line.startswith("| ") and line.split("|")[1].strip() in PLANNERS}
    # Success, Rate, ..., Invalid, Crashes, Timeouts, Over time, Repaired
    assert rows["A"][:2] == ["2/4", "50.0%"] and rows["A"][-5:] == ["1", "0", "1", "1", "0"]
    assert rows["B"][-5:] == ["0", "1", "0", "0", "1"]
    assert rows["C"][:2] == ["0/4", "0.0%"] and rows["C"][-5:] == ["0", "0", "4", "4", "0"]
    assert rows["A"][4] == "5.500 ± 0.500" and rows["A"][5] == "5.000"  # length mean ± std, common length


class Sleeper(ob.Planner):
    """Ignores its termination condition: works 30 ms, then reports a timeout."""

    def __init__(self, si):
        super().__init__(si, "Sleeper")

    def solve(self, ptc):  # noqa: D102 (OMPL API)
        time.sleep(0.03)
        return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)


BENCH_SLACK_S = 0.1
"""Slack on a run's time as ``ot.Benchmark`` measures it: it runs the planner in a new thread, and on this
project's 2-core machine with two trainings running that thread started up to 55 ms late (measured)."""


def test_bench_at_one_millisecond(small_house, tmp_path):
    """At 1 ms FMM (travel time alone 25-40 ms here) returns TIMEOUT at once; a planner that overruns is over time."""
    limit = 0.001
    queries = sample_queries(small_house, 0.2, 2, seed=11)
    res = run_benchmark(small_house, 0.2, {"fmm": lambda si: FMMPlanner(si, small_house, 0.2), "Sleeper": Sleeper},
                        queries, limit, tmp_path, progress=False, plots=False)
    fmm = res["instances"]["fmm"]
    assert fmm.time_limit == limit  # the runner told it its limit
    assert fmm.seconds_per_cell == SECONDS_PER_CELL  # never marched: the rate is only learnt from a travel time
    runs = {(r.planner, r.query): r for r in res["runs"]}
    for q in range(2):
        assert runs["fmm", q].status == STATUS_TIMEOUT and not runs["fmm", q].success
        assert runs["fmm", q].time < limit + BENCH_SLACK_S, runs["fmm", q].time
        assert runs["Sleeper", q].time >= 0.03
    stats = res["summary"]["planners"]
    assert (stats["fmm"]["n_timeout"], stats["fmm"]["n_success"]) == (2, 0)
    assert stats["Sleeper"]["n_over_time"] == 2  # 30 ms > 1.1 x 1 ms + 5 ms
    assert res["summary"]["config"]["over_time_s"] == pytest.approx(0.0061)
