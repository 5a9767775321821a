"""The fbnt-ompl command line, run as a subprocess: plan/validate contract, exit codes, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest


CONTRACT = {"start", "goal", "planner", "status", "time_s", "path", "length", "valid", "min_clearance"}


def cli(*args, cwd=None, timeout=180):
    return subprocess.run([sys.executable, "-m", "fbnt_ompl.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


def error_lines(stderr: str) -> list[str]:
    """Lines of stderr that are not argparse's usage block (which starts with 'usage:' and is indented after)."""
    out, in_usage = [], False
    for line in stderr.splitlines():
        if line.startswith("usage:"):
            in_usage = True
            continue
        if in_usage and (line.startswith(" ") or not line.strip()):
            continue
        in_usage = False
        if line.strip():
            out.append(line)
    return out


def assert_input_error(r, *words):
    assert r.returncode == 2, (r.returncode, r.stdout[-1000:], r.stderr[-2000:])
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout
    lines = error_lines(r.stderr)
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("fbnt-ompl"), lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """Three seeded RRTConnect queries on small_house, written with --json."""
    d = tmp_path_factory.mktemp("plan")
    out = d / "out.json"
    r = cli("plan", "small_house", "--planner", "rrtconnect", "--queries", 3, "--seed", 5, "--json", out,
            "--time-limit", 5)
    return r, out


def test_plan_writes_contract_records(planned):
    r, out = planned
    assert r.returncode == 0, r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    assert "3/3 valid" in r.stdout
    recs = json.loads(out.read_text())
    assert isinstance(recs, list) and len(recs) == 3
    for rec in recs:
        assert set(rec) == CONTRACT
        assert rec["planner"] == "rrtconnect" and rec["status"] == "exact" and rec["valid"] is True
        assert len(rec["start"]) == 2 and len(rec["goal"]) == 2
        path = np.asarray(rec["path"])
        assert path.ndim == 2 and path.shape[1] == 2 and len(path) >= 2
        assert rec["length"] == pytest.approx(np.linalg.norm(np.diff(path, axis=0), axis=1).sum(), rel=1e-5)
        assert rec["min_clearance"] > 0 and rec["time_s"] > 0


def test_validate_accepts_planned_paths(planned):
    _, out = planned
    r = cli("validate", "small_house", out)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.count(": valid") == 3 and "3/3 paths valid" in r.stdout


def test_validate_rejects_path_through_wall(tmp_path, small_house, planned, segment_through_wall):
    _, out = planned
    a, b, _ = segment_through_wall(small_house)
    recs = json.loads(out.read_text())
    recs.append({"start": a.tolist(), "goal": b.tolist(), "path": [a.tolist(), b.tolist()]})
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(recs))
    r = cli("validate", "small_house", bad)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    assert "path 3: INVALID" in r.stdout and "collid" in r.stdout
    assert "path 0: valid" in r.stdout and "3/4 paths valid" in r.stdout
    # a bare list of paths (no records) works too
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps([[a.tolist(), b.tolist()]]))
    r = cli("validate", "small_house", bare)
    assert r.returncode == 1 and "path 0: INVALID" in r.stdout


def test_validate_missing_and_malformed_file(tmp_path):
    assert_input_error(cli("validate", "small_house", tmp_path / "nope.json"), "nope.json")
    broken = tmp_path / "broken.json"
    broken.write_text("[[[1, 2], ")
    assert_input_error(cli("validate", "small_house", broken), "broken.json")


def test_missing_map_file(tmp_path):
    assert_input_error(cli("plan", tmp_path / "gone.yaml", "--planner", "rrtconnect", "--queries", 1), "gone.yaml")


def test_malformed_yaml(tmp_path):
    (tmp_path / "bad.yaml").write_text("image: x.pgm\nresolution: [oops\n")
    assert_input_error(cli("plan", tmp_path / "bad.yaml", "--planner", "rrtconnect", "--queries", 1), "bad.yaml")


def test_malformed_pgm(tmp_path):
    (tmp_path / "broken.pgm").write_bytes(b"P5\n10 10\n255\nabc")
    (tmp_path / "m.yaml").write_text("image: broken.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n")
    assert_input_error(cli("show", tmp_path / "m.yaml", "-o", tmp_path / "m.png"), "broken.pgm")
    assert not (tmp_path / "m.png").exists()


def test_start_in_collision(small_house, cell_centre, deep_wall_cell):
    wall = cell_centre(small_house, deep_wall_cell(small_house, 0.1))
    goal = cell_centre(small_house, np.argwhere(small_house.signed_distance_grid > 0.5)[0])
    r = cli("plan", "small_house", "--planner", "rrtconnect", "--start", *wall, "--goal", *goal)
    assert_input_error(r, "start", "collision")


def test_point_outside_the_map(small_house, cell_centre):
    goal = cell_centre(small_house, np.argwhere(small_house.signed_distance_grid > 0.5)[0])
    r = cli("plan", "small_house", "--planner", "rrtconnect", "--start", 100.0, 0.0, "--goal", *goal)
    assert_input_error(r, "start", "outside the map")


def test_negative_robot_radius():
    r = cli("plan", "small_house", "--planner", "rrtconnect", "--queries", 1, "--robot-radius", -0.1)
    assert_input_error(r, "robot radius")


def test_bad_query_arguments(tmp_path):
    assert_input_error(cli("plan", "small_house", "--planner", "rrtconnect", "--start", 0, 0), "--goal")
    assert_input_error(cli("plan", "small_house", "--planner", "rrtconnect", "--queries", tmp_path / "q.json"), "q.json")


def test_queries_command_then_plan_from_file(tmp_path):
    q = tmp_path / "q.json"
    r = cli("queries", "small_house", "-n", 2, "-o", q, "--seed", 3)
    assert r.returncode == 0, r.stderr
    assert np.asarray(json.loads(q.read_text())).shape == (2, 4)
    out = tmp_path / "o.json"
    r = cli("plan", "small_house", "--planner", "fmm", "--queries", q, "--json", out)
    assert r.returncode == 0, r.stderr
    recs = json.loads(out.read_text())
    assert [rec["planner"] for rec in recs] == ["fmm", "fmm"] and all(rec["valid"] for rec in recs)


def test_show_writes_png(tmp_path):
    out = tmp_path / "x.png"
    r = cli("show", "small_house", "-o", out)
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.stat().st_size > 1000


MODEL = Path(__file__).resolve().parents[2] / "models" / "small_house.pt"


@pytest.mark.parametrize("extra", [(), ("--guard", 0, "--no-fallback")])
def test_plan_fbnt_with_shipped_model_and_descent_switches(tmp_path, extra):
    out = tmp_path / "fbnt.json"
    r = cli("plan", "small_house", "--planner", "fbnt", "--model", MODEL, "--queries", 4, "--seed", 2,
            "--json", out, *extra)
    assert r.returncode == 0, r.stderr[-2000:]
    recs = json.loads(out.read_text())
    assert len(recs) == 4 and all(CONTRACT <= set(rec) for rec in recs)
    assert all(rec["valid"] == (rec["status"] == "exact") for rec in recs)
    assert sum(rec["valid"] for rec in recs) >= 3  # measured 4/4 both ways; the planner must actually plan


def test_plan_rejects_negative_guard():
    r = cli("plan", "small_house", "--planner", "fbnt", "--model", MODEL, "--guard", -1, "--queries", 1)
    assert_input_error(r, "guard -1", ">= 0")
