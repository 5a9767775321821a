"""``fbnt-ompl bench``: planner specs, and a tiny run through the CLI that writes every output."""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys

import pytest

from fbnt_ompl.bench.suite import parse_specs
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.ompl.scene import PlannerSpec


def test_parse_specs():
    assert parse_specs("fbnt, rrtconnect,aitstar+fbnt") == [PlannerSpec("fbnt"), PlannerSpec("rrtconnect"),
                                                         PlannerSpec("aitstar", "fbnt")]
    assert parse_specs("bitstar+fbnt") == [PlannerSpec("bitstar", "fbnt")]  # runs without pruning (planning.py)
    assert parse_specs("fbnt+repair,eitstar", "time") == [PlannerSpec("fbnt", "repair", "time"),
                                                       PlannerSpec("eitstar", "euclidean", "time")]
    assert [s.key for s in parse_specs("fbnt+repair,aitstar+fbnt,fmm")] == ["fbnt+repair", "aitstar+fbnt", "fmm"]
    for bad, msg in [("rrt", "expected one of"), ("rrtconnect+fbnt", "learned heuristic"),
                     ("aitstar+magic", "heuristic"), ("fmm,fmm", "twice"), ("", "empty")]:
        with pytest.raises(InputError, match=msg):
            parse_specs(bad)


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "fbnt_ompl.cli", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)


def test_bench_cli_writes_log_db_summary_and_plots(tmp_path):
    out = tmp_path / "b"
    r = _cli("bench", "small_house", "--planners", "rrtconnect,fmm", "--queries", "2", "--time-limit", "5",
             "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "| rrtconnect |" in r.stdout and "| fmm |" in r.stdout
    summary = json.loads((out / "summary.json").read_text())
    runs = json.loads((out / "runs.json").read_text())
    for key in ("rrtconnect", "fmm"):
        mine = [x for x in runs if x["planner"] == key]
        assert summary["planners"][key]["n_success"] == sum(x["success"] for x in mine)
    # paths against FMM's time-optimal path: the FMM baseline's own is that path (simplified), RRTConnect's is not faster
    assert summary["quality"]["fmm"]["queries"] == 2
    assert summary["quality"]["fmm"]["time_ratio"]["median"] == pytest.approx(1.0, abs=0.02)
    assert summary["quality"]["rrtconnect"]["time_ratio"]["median"] >= 0.98
    assert "Path quality against FMM's time-optimal path" in (out / "summary.md").read_text()
    with sqlite3.connect(out / "benchmark.db") as db:
        assert db.execute("select count(*) from runs").fetchone()[0] == 4
        configs = dict(db.execute("select name, settings from plannerConfigs").fetchall())
    # Python planners declare no OMPL parameters: the runner logs their settings (and the inner planner's) instead
    assert "range = " in configs["geometric_rrtconnect"] and "smooth = 1" in configs["geometric_rrtconnect"]
    assert "speed_model = tsdf" in configs["geometric_fmm"] and "robot_radius = 0.2" in configs["geometric_fmm"]
    with sqlite3.connect(out / "benchmark_map.db") as db:  # one experiment for the map, one run per query
        assert db.execute("select name from experiments").fetchall() == [("small_house",)]
        per_planner = dict(db.execute("select plannerConfigs.name, count(*) from runs join plannerConfigs "
                                      "on runs.plannerid = plannerConfigs.id group by plannerid").fetchall())
        assert per_planner == {"geometric_rrtconnect": 2, "geometric_fmm": 2}
    assert (out / "plots" / "time.png").exists() and list((out / "logs").glob("query_*.log"))


def test_bench_cli_bad_input(tmp_path):
    r = _cli("bench", "small_house", "--planners", "rrtconnect,warp", cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "warp" in r.stderr
    r = _cli("bench", "small_house", "--planners", "fbnt", "--queries", "2", cwd=tmp_path)
    assert r.returncode == 2 and "--model" in r.stderr
    r = _cli("demo", "--model", str(tmp_path / "missing.pt"), cwd=tmp_path)
    assert r.returncode == 2 and "train" in r.stderr


def test_one_collision_model_per_command(tmp_path, monkeypatch):
    """The queries, the OMPL checker, the validator and the roadmap warm-up share one FCL model."""
    import fbnt_ompl.core.collision as collision
    from fbnt_ompl.cli.commands import main

    built = []
    original = collision.CollisionModel.__init__

    def counting(self, *args, **kwargs):
        built.append(1)
        original(self, *args, **kwargs)

    monkeypatch.setattr(collision.CollisionModel, "__init__", counting)
    assert main(["bench", "small_house", "--planners", "rrtconnect,lazyprm,fmm", "--queries", "2", "--time-limit", "2",
                 "--out", str(tmp_path / "b")]) == 0
    assert len(built) == 1
