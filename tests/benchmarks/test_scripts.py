"""The benchmark scripts that made the README's tables run and print what their tables need.

Each runs as a user runs it (a subprocess from the checkout), on a tiny map or budget, or on the committed results.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from fbnt_ompl.core.maps.ros import save_ros_map
from fbnt_ompl.core.world import GridWorld

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "benchmarks"
TINY_FIELD = {"decomposition": {"subdomains": [2, 2], "bounds": "map"},
              "model": {"fourier_features": 8, "hidden": [16, 16], "embedding": 8},
              "train": {"epochs": 2, "pairs_per_epoch": 1000, "pairs_per_m2": 0.0, "batch_size": 500,
                        "local_extent": 1.5, "td": {"pairs": 100}, "mining": {"queries": 10}}}


def run(script: str, *args, cwd: Path = ROOT, timeout: int = 600) -> subprocess.CompletedProcess:
    r = subprocess.run([sys.executable, str(BENCH / script), *map(str, args)], capture_output=True, text=True,
                       cwd=cwd, timeout=timeout)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Traceback" not in r.stderr
    return r


@pytest.fixture(scope="module")
def tiny_map(tmp_path_factory) -> Path:
    """A folder with ``tiny.yaml`` (4 x 3 m, a wall from the lower border) and ``field.yaml`` (a seconds-long field)."""
    d = tmp_path_factory.mktemp("bench_scripts")
    occ = np.zeros((40, 30), bool)
    occ[18:22, :20] = True
    save_ros_map(GridWorld(occ, 0.1, np.zeros(2), name="tiny"), d / "tiny.yaml")
    (d / "field.yaml").write_text(yaml.safe_dump(TINY_FIELD))
    return d


def test_field_suite_trains_through_the_pipeline_and_tabulates(tiny_map):
    out = tiny_map / "suite"
    out.mkdir()
    for m in ("small_house", "depot"):  # reports of an earlier run in the folder: their rows stay in the summary
        shutil.copy(BENCH / "results" / "field_suite" / "default" / f"{m}.json", out)
    r = run("field_suite.py", "--maps", "tiny.yaml", "--config", "field.yaml", "--queries", 4, "--jobs", 1,
            "--robot-radius", 0.1, "--out", out, cwd=tiny_map)
    rep = json.loads((out / "tiny.yaml.json").read_text())
    assert rep["epochs"] == 2 and rep["success_guarded"]["queries"] == 4 and "by_range" in rep["success_field"]
    assert rep["config"]["model"]["hidden"] == [16, 16]  # the config file's field, trained by the pipeline
    from fbnt_ompl.field.checkpoint import read_checkpoint

    extra = read_checkpoint(out / "tiny.yaml.pt")["extra"]
    assert "subgoals" in extra and extra["report"]["success_guarded"]["queries"] == 4
    assert "tiny.yaml" in r.stdout and (out / "summary.md").exists()
    assert rep["bound"]["pairs"] == 4 and "quality" in rep["success_field"]  # issue 24's figures, on the same queries
    assert "| tiny.yaml | field's own descent |" in r.stdout
    summary = (out / "summary.md").read_text()
    assert all(f"| {m} |" in summary for m in ("small_house", "depot", "tiny.yaml")), summary
    assert f"(`{tiny_map / 'field.yaml'}`)" in summary.splitlines()[0]  # outside the checkout: named absolute


def test_train_speed_sets_two_result_folders_side_by_side(tmp_path):
    """The CPU-time ratio per map of two field-suite folders, with the quality figures of both; maps only one folder
    has are left out; a folder that is not one is a one-line error (exit 2)."""
    committed = BENCH / "results" / "field_suite" / "wall_normal"
    before, after = tmp_path / "before", tmp_path / "after"
    for folder, scale in ((before, 1.0), (after, 0.25)):
        folder.mkdir()
        rep = json.loads((committed / "small_house.json").read_text())
        rep["cpu_s"] *= scale
        (folder / "small_house.json").write_text(json.dumps(rep))
    shutil.copy(committed / "cabin.json", before / "cabin.json")
    out = run("train_speed.py", "--before", before, "--after", after).stdout
    rows = [ln for ln in out.splitlines() if ln.startswith("| small_house")]
    assert len(rows) == 1 and "| 0.25x |" in rows[0] and "100.0 -> 100.0" in rows[0]
    assert "| cabin" not in out
    r = subprocess.run([sys.executable, str(BENCH / "train_speed.py"), "--before", tmp_path / "none", "--after", after],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "not a results folder" in r.stderr and "Traceback" not in r.stderr


def test_early_stop_replays_the_rule_on_recorded_held_out_losses(tmp_path):
    """The epoch where each rule would stop: a loss that stalls after epoch 10 of 20 stops a patience of 3 at epoch
    13 (the rule starts at half of training), one that keeps falling by 5 % an epoch never; no recorded loss and bad
    rules are one-line errors (exit 2)."""
    stalls = [1.0 / (e + 1) for e in range(10)] + [0.1] * 10
    falls = [0.95 ** e for e in range(20)]
    for name, h in (("small_house", stalls), ("depot", falls)):
        (tmp_path / f"{name}.json").write_text(json.dumps({"map": name, "held_out": h}))
    out = run("early_stop.py", tmp_path, "--patience", 3, "--min-delta", 0.01).stdout
    row = {ln.split("|")[1].strip(): ln for ln in out.splitlines() if ln.startswith("| ")}
    assert "| 13 (35 % saved) |" in row["small_house"] and row["depot"].rstrip().endswith("| - |")
    empty = tmp_path / "empty"
    empty.mkdir()
    for args in ((empty,), (tmp_path, "--min-delta", 1.5)):
        r = subprocess.run([sys.executable, str(BENCH / "early_stop.py"), *map(str, args)], capture_output=True,
                           text=True, cwd=ROOT)
        assert r.returncode == 2 and "Traceback" not in r.stderr and r.stderr.count("\n") == 1


@pytest.mark.parametrize("table", ["gibson", "realworld"])
def test_paper_tables_print_the_committed_sweep_results(table):
    r = run("paper_tables.py", table)
    header = next(line for line in r.stdout.splitlines() if line.startswith("| map |"))
    assert header.split("|")[2:-1] == [" fbnt ", " ntfields ", " pntfields ", " rrtconnect ", " lazyprm ", " fmm "]
    rows = [line for line in r.stdout.splitlines() if line.startswith("| ") and "m^2" in line]
    assert len(rows) == {"gibson": 10, "realworld": 2}[table]
    assert all(row.count("%") == 6 for row in rows), rows  # a success rate in every planner's cell


def test_field_suite_table_of_the_committed_results(tmp_path):
    src = BENCH / "results" / "field_suite" / "default"
    out = tmp_path / "default"
    shutil.copytree(src, out)
    r = run("field_suite.py", "--table-only", "--out", out)
    for m in ("small_house", "willow_garage", "den520d"):
        assert m in r.stdout
    assert (out / "success_by_range.png").exists()


def _digests(folder: Path) -> dict[str, str]:
    import hashlib

    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_table_only_over_a_subset_leaves_every_committed_result_as_it_is():
    results = BENCH / "results"
    before = _digests(results)
    r = run("field_suite.py", "--table-only", "--name", "wall_normal", "--config", "benchmarks/configs/wall_normal.yaml",
            "--maps", "small_house", "depot")
    assert "| small_house |" in r.stdout and "| depot |" in r.stdout and "| den520d |" not in r.stdout
    assert "(`benchmarks/configs/wall_normal.yaml`)" in r.stdout.splitlines()[0]
    r = run("heuristic.py", "--objective", "length", "--table-only", "--maps", "small_house")
    assert "| small_house | bitstar |" in r.stdout and "| depot |" not in r.stdout
    r = run("planners.py", "--table-only", "--maps", "small_house")
    assert "| small_house | gridastar |" in r.stdout and "| depot |" not in r.stdout
    assert _digests(results) == before


def test_a_subset_heuristic_table_keeps_the_other_maps_rows(tmp_path):
    out = tmp_path / "length"
    shutil.copytree(BENCH / "results" / "heuristic" / "length", out)
    (out / "summary.md").unlink()
    run("heuristic.py", "--objective", "length", "--table-only", "--maps", "small_house", "--out", out)
    summary = (out / "summary.md").read_text()
    assert "| small_house | bitstar |" in summary and "| depot | bitstar |" in summary


def test_planners_runs_each_planner_raw_and_refined_and_keeps_other_maps_rows(tmp_path):
    """Two queries on the small house with three planners into a folder that holds another map's result: a row per
    planner, the once-per-map costs, and the other map's rows kept in the summary."""
    out = tmp_path / "planners"
    out.mkdir()
    other = json.loads((BENCH / "results" / "planners" / "depot.json").read_text())
    (out / "depot.json").write_text(json.dumps(other))
    r = run("planners.py", "--maps", "small_house", "--planners", "fbnt", "gridastar", "gridastar+refine",
            "--queries", 2, "--time-limit", 2, "--jobs", 1, "--out", out)
    rows = [[c.strip() for c in line.split("|")[1:-1]] for line in r.stdout.splitlines()
            if line.startswith("| small_house |") and "%" in line]
    assert [row[1] for row in rows] == ["fbnt", "gridastar", "gridastar+refine"], r.stdout
    by = {row[1]: row for row in rows}
    assert float(by["gridastar"][-1]) == float(by["gridastar+refine"][-1]) > 0  # one costmap for both
    assert float(by["fbnt"][-1]) > 0  # the shipped field's training time
    saved = json.loads((out / "small_house.json").read_text())
    assert "files" not in saved and saved["config"]["n_queries"] == 2
    summary = (out / "summary.md").read_text()
    assert "| depot | gridastar |" in summary and "| small_house | gridastar |" in summary
    assert (out / "planners.png").exists()


def test_grid_astar_compares_tcod_with_scikit_image_or_says_what_is_missing():
    r = subprocess.run([sys.executable, str(BENCH / "grid_astar.py"), "--maps", "small_house", "--queries", "2"],
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert "Traceback" not in r.stderr
    try:
        import skimage  # noqa: F401
    except ImportError:
        assert r.returncode == 2 and "scikit-image" in r.stderr
        return
    assert r.returncode == 0, r.stderr[-2000:]
    row = next(line for line in r.stdout.splitlines() if line.startswith("| small_house |"))
    cells = [c.strip() for c in row.split("|")[1:-1]]
    assert float(cells[2]) > 0 and float(cells[3]) > 0 and float(cells[4]) > 0 and 0.9 < float(cells[6]) < 1.1, row


def test_baselines_print_a_row_per_planner():
    r = run("baselines.py", "--maps", "small_house", "--planners", "rrtconnect", "fmm", "--queries", 2,
            "--time-limit", 2)
    rows = [line for line in r.stdout.splitlines() if line.startswith("| small_house |")]
    assert [row.split("|")[2].strip() for row in rows] == ["rrtconnect", "fmm"], r.stdout
    assert all(row.split("|")[3].strip().endswith("%") for row in rows), r.stdout


def test_fbnt_planner_benchmark_prints_its_timing():
    r = run("fbnt_planner.py", "--map", "small_house", "--model", ROOT / "models" / "small_house.pt", "--queries", 3)
    assert "planning time: median" in r.stdout and "solved by: direct" in r.stdout


def test_field_directions_prints_a_row_per_bin_and_writes_json(tmp_path):
    r = run("field_directions.py", "--maps", "small_house", "--goals", 2, "--points", 40, "--out", tmp_path / "d.json")
    rows = [line for line in r.stdout.splitlines() if line.startswith("| small_house |")]
    assert rows and all(row.count("%") >= 5 for row in rows), r.stdout
    rep = json.loads((tmp_path / "d.json").read_text())["maps"]["small_house"]
    assert rep["goals"] == 2 and len(rep["bins"]) == 5
    bad = subprocess.run([sys.executable, str(BENCH / "field_directions.py"), "--maps", "no_such_map"],
                         capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "no_such_map" in bad.stderr and "Traceback" not in bad.stderr


def test_planner_settings_prints_solved_counts_with_the_catalogue_settings(tmp_path):
    from fbnt_ompl.ompl.registry import PLANNER_SETTINGS

    r = run("planner_settings.py", "--map", "small_house", "--planners", "aitstar", "rrtstar", "--queries", 2,
            "--time-limit", 1, "--jobs", 1, "--out", tmp_path,
            "--set", "rrtstar:range=1.5")
    rows = {line.split("|")[1].strip(): line for line in r.stdout.splitlines() if line.startswith("| ") and "/2 |" in line}
    assert set(rows) == {"aitstar", "rrtstar"}
    assert f"samples_per_batch={PLANNER_SETTINGS['aitstar']['samples_per_batch']}" in rows["aitstar"]
    assert "range=1.5" in rows["rrtstar"]
    saved = json.loads((tmp_path / "aitstar.json").read_text())
    assert 0 <= saved["solved"] <= saved["queries"] == 2


def test_heuristic_benchmark_runs_each_way_of_using_the_field(tmp_path):
    """Two queries on the small house, 0.3 s each: a row per planner and way, the seeded rows with the time fbnt took
    inside the planner's time, the estimate row with the estimate's calls; the best-estimate way only for EIT*."""
    r = run("heuristic.py", "--maps", "small_house", "--planners", "bitstar", "eitstar", "--heuristics", "euclidean",
            "fbnt-estimate", "fbnt-seed", "--queries", 2, "--budgets", 0.1, 0.3, "--jobs", 1, "--out", tmp_path)
    rows = [[c.strip() for c in line.split("|")[1:-1]] for line in r.stdout.splitlines()
            if line.startswith("| small_house")]
    got = {(row[1], row[2]) for row in rows}
    assert got == {("bitstar", "euclidean"), ("bitstar", "fbnt-seed"), ("eitstar", "euclidean"),
                   ("eitstar", "fbnt-estimate"), ("eitstar", "fbnt-seed")}, got
    seeded = json.loads((tmp_path / "small_house__bitstar__fbnt-seed.json").read_text())
    assert all(run_["seed_s"] is not None and run_["seed_s"] > 0 for run_ in seeded["runs"])
    estimate = json.loads((tmp_path / "small_house__eitstar__fbnt-estimate.json").read_text())
    assert estimate["heuristic_calls"]["estimate"] > 0 and estimate["heuristic_calls"]["per_call_us"] > 0


def test_parallel_training_compares_worker_counts(tiny_map):
    pytest.importorskip("ray")
    out = tiny_map / "parallel.json"
    r = run("parallel_training.py", "--map", "tiny.yaml", "--config", "field.yaml", "--robot-radius", 0.1,
            "--workers", 1, 2, "--seeds", 0, 1, "--out", out, cwd=tiny_map)
    data = json.loads(out.read_text())
    assert [(row["seed"], row["workers"]) for row in data["rows"]] == [(0, 1), (0, 2), (1, 1), (1, 2)]
    assert all(row["epochs"] == 2 and np.isfinite(row["held_out_loss"]) for row in data["rows"])
    assert "| 0 | 2 (1) |" in r.stdout and "noise: 1 worker(s)" in r.stdout and "scaling on paper" in r.stdout
    assert len(data["scaling"]) == 16 and data["step_per_pair_s"] > 0


def _field_suite_module():
    import importlib.util

    spec = importlib.util.spec_from_file_location("field_suite", BENCH / "field_suite.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_field_suite_sizes_fbnt_by_the_fields_own_parameter_count(tiny_map):
    """``--parameters N`` for fbnt: ``--hidden W,W`` with the width whose field has the count nearest N."""
    from fbnt_ompl.core.maps import load_map
    from fbnt_ompl.train.options import TrainOptions
    from fbnt_ompl.train.trainer import build_model

    fs = _field_suite_module()
    world = load_map(str(tiny_map / "tiny.yaml"))
    options = TrainOptions(config=str(tiny_map / "field.yaml"))
    hidden = fs.fbnt_hidden(world, options, 0.1, 5000)
    counts = {w: build_model(world, TrainOptions(config=options.config, hidden=f"{w},{w}").resolve(2, 0.1, 0)).n_params()
              for w in range(2, 40)}
    best = min(counts, key=lambda w: abs(counts[w] - 5000))
    assert hidden == f"{best},{best}" and counts[2] < 5000 < counts[39]
    assert fs.fbnt_hidden(world, TrainOptions(method="ntfields"), 0.1, 5000) is None  # sized by --parameters


def _goal_report(area, bins, success=1.0, time=(1.0, 1.2), length=1.05, clearance=0.9, bound=(0.95, 1.01)):
    rows = [{"bin": b, "queries": q, "success": s if q else None} for b, q, s in bins]
    quality = {"time_ratio": {"median": time[0], "p90": time[1]}, "length_ratio": {"median": length},
               "clearance": {"ratio": clearance}}
    return {"free_area_m2": area, "success_guarded": {"success": success, "quality": quality},
            "success_field": {"by_range": rows}, "bound": {"median": bound[0], "p95": bound[1]}}


def test_goal_checks_apply_issue_24s_thresholds():
    fs = _field_suite_module()
    small = [("0-6", 20, 1.0), ("6-12", 50, 0.98), ("12-25", 30, 0.97), ("25-50", 5, 0.2), ("50+", 0, None)]
    c = fs.goal_checks(_goal_report(300.0, small))
    assert c["goal1"][1] and c["goal2"] == (("12-25", 0.97, 0.97), True) and c["goal3"][1]  # a 5-query bin is left out
    c = fs.goal_checks(_goal_report(300.0, small, time=(1.0, 1.26), bound=(0.92, 1.0)))
    assert not c["goal1"][1] and not c["goal3"][1]
    assert not fs.goal_checks(_goal_report(300.0, small, success=0.995))["goal1"][1]  # 100 % success is part of it
    assert not fs.goal_checks(_goal_report(300.0, small, clearance=0.79))["goal1"][1]
    big = [("0-6", 0, None), ("6-12", 10, 0.5), ("12-25", 30, 0.9), ("25-50", 60, 0.91), ("50+", 100, 0.95)]
    c = fs.goal_checks(_goal_report(3000.0, big))  # beyond 1,100 m^2: 90 % beyond 25 m only
    assert c["goal2"] == (("25-50", 0.91, 0.90), True)
    assert fs.goal_checks(_goal_report(1000.0, big))["goal2"] == (("6-12", 0.5, 0.97), False)
    assert fs.goal_checks({})["goal1"] is None and fs.goal_checks({})["goal3"] is None


def test_refine_stages_pairs_the_staged_band_with_the_one_stage_band(tmp_path):
    r = run("refine_stages.py", "--maps", "small_house", "--queries", 3, "--out", tmp_path)
    assert any(line.startswith("| small_house |") for line in r.stdout.splitlines()), r.stdout
    rep = json.loads((tmp_path / "small_house.json").read_text())
    assert set(rep["refiners"]) == {"staged", "one-stage"} and rep["time_ratio"]["n"] == 3
    assert (tmp_path / "summary.md").is_file()
    bad = subprocess.run([sys.executable, str(BENCH / "refine_stages.py"), "--maps", "no_such_map"],
                         capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "no_such_map" in bad.stderr and "Traceback" not in bad.stderr


def test_first_patience_pairs_the_patiences_and_restores_the_default():
    r = run("first_patience.py", "--maps", "small_house", "--queries", 3, "--patience", 100, 20)
    rows = [line for line in r.stdout.splitlines() if line.startswith("| small_house |")]
    assert [row.split("|")[2].strip() for row in rows] == ["100", "20"], r.stdout
    assert rows[0].split("|")[6].strip() == "1.00x"
    bad = subprocess.run([sys.executable, str(BENCH / "first_patience.py"), "--patience", "0"],
                         capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "--patience" in bad.stderr and "Traceback" not in bad.stderr


def test_query_speed_prints_fbnt_against_grid_astar_with_the_shares(tmp_path):
    """One row per planner for the map, the ratio to grid A*'s median, the shares of the pieces (summing to 100 %
    with the rest) and the share of refinements without the band; the figures in OUT/MAP.json."""
    out = run("query_speed.py", "--maps", "small_house", "--queries", 5, "--no-quality", "--startup-runs", 0,
              "--out", tmp_path).stdout
    rows = [ln for ln in out.splitlines() if ln.startswith("| small_house")]
    assert len(rows) == 2 and "| gridastar | 100.0% |" in rows[1] and "| 1.00x |" in rows[1]
    data = json.loads((tmp_path / "small_house.json").read_text())
    fbnt = data["planners"]["fbnt"]
    assert fbnt["success"] == 1.0 and fbnt["vs_gridastar"] > 0
    shares = fbnt["shares"]
    assert sum(shares[p] for p in ("descent", "refinement", "simplification", "motion checks", "rest")) \
        == pytest.approx(1.0)
    assert 0.0 <= shares["band_skipped"] <= 1.0
