"""Commands end to end on tiny maps: train, plan with the result, demo, Ctrl-C, and one smoke test per option.

Each option's test checks what the option is for (a file appears, a number changes), not only exit code 0.
"""

from __future__ import annotations

import hashlib
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from fbnt_ompl.cli.commands import main
from fbnt_ompl.core.maps.ros import save_ros_map
from fbnt_ompl.core.world import GridWorld

ROOT = Path(__file__).resolve().parents[2]
HOUSE_MODEL = ROOT / "models" / "small_house.pt"
SCEN_32 = ROOT / "maps" / "movingai" / "room-32-32-4-random-1.scen"
PNG = b"\x89PNG\r\n\x1a\n"
INTERRUPTED = (130, -signal.SIGINT)
"""Exit statuses of an interrupted command: 130, or death by SIGINT, which CPython chooses itself after a
KeyboardInterrupt passed through code it evaluated from C (its shell status is 130 too)."""


def run(argv, capsys) -> tuple[int, str, str]:
    """Exit code, stdout and stderr of ``fbnt-ompl ARGV`` in this process."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    assert "Traceback" not in err, err
    return code, out, err


def tiny_field_config(path: Path, pairs: int = 2000, epochs: int = 3) -> Path:
    """A FieldConfig YAML for a fast field: 2x2 subdomains, tiny SIRENs."""
    cfg = {"decomposition": {"subdomains": [2, 2], "bounds": "map"},
           "model": {"fourier_features": 8, "hidden": [16, 16], "embedding": 8},
           "train": {"epochs": epochs, "pairs_per_epoch": pairs, "pairs_per_m2": 0.0, "batch_size": 1000,
                     "local_extent": 1.5, "td": {"pairs": 200}, "mining": {"queries": 20}}}
    path.write_text(yaml.safe_dump(cfg))
    return path


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A 4 x 3 m ROS map with a wall from the lower border (gap above 2 m), and a trained tiny field for it."""
    d = tmp_path_factory.mktemp("tiny")
    occ = np.zeros((40, 30), bool)
    occ[18:22, :20] = True
    save_ros_map(GridWorld(occ, 0.1, np.zeros(2), name="tiny"), d / "tiny.yaml")
    return {"dir": d, "map": d / "tiny.yaml", "config": tiny_field_config(d / "field.yaml")}


@pytest.fixture(scope="module")
def trained(tiny):
    """``fbnt-ompl train`` run end to end (a subprocess: progress, report, the saved checkpoint)."""
    model = tiny["dir"] / "tiny.pt"
    r = subprocess.run([sys.executable, "-m", "fbnt_ompl.cli", "train", tiny["map"], "-o", model, "--config",
                        tiny["config"], "--robot-radius", "0.1", "--report-queries", "6", "--json", "--seed", "3"],
                       capture_output=True, text=True, timeout=600)
    return r, model


def test_train_end_to_end_writes_a_loadable_field_and_its_report(trained, tiny):
    from fbnt_ompl.field.checkpoint import load_field
    from fbnt_ompl.core.maps import load_map

    r, model = trained
    assert r.returncode == 0, r.stderr[-2000:]
    report = json.loads(r.stdout)
    assert report["success"]["queries"] == 6 and "by_range" in report["success"]
    assert report["parameters"] > 0 and report["epochs"] == 3
    field = load_field(model, load_map(str(tiny["map"])), robot_radius=0.1)
    assert field.meta["extra"]["report"]["parameters"] == report["parameters"]
    assert "subgoals" in field.meta["extra"]


def test_plan_with_the_trained_field(trained, tiny, capsys):
    r, model = trained
    assert r.returncode == 0
    out = tiny["dir"] / "plan.json"
    code, stdout, _ = run(["plan", tiny["map"], "--planner", "fbnt", "--model", model, "--robot-radius", 0.1,
                           "--queries", 4, "--json", out], capsys)
    assert code == 0
    recs = json.loads(out.read_text())
    assert len(recs) == 4 and f"fbnt: {sum(r['valid'] for r in recs)}/4 valid" in stdout
    assert all(r["valid"] == (r["status"] == "exact") for r in recs)


@pytest.fixture(scope="module")
def trained_ntfields(tiny):
    """``fbnt-ompl train --method ntfields`` for a three-second budget (a subprocess)."""
    model = tiny["dir"] / "tiny_ntf.pt"
    r = subprocess.run([sys.executable, "-m", "fbnt_ompl.cli", "train", tiny["map"], "-o", model, "--method", "ntfields",
                        "--parameters", "3000", "--time-budget", "3", "--robot-radius", "0.1", "--report-queries", "4",
                        "--json", "--no-progress"], capture_output=True, text=True, timeout=600)
    return r, model


def test_train_a_baseline_and_plan_with_it(trained_ntfields, trained, tiny, capsys):
    from fbnt_ompl.field.checkpoint import read_checkpoint

    r, model = trained_ntfields
    assert r.returncode == 0, r.stderr[-2000:]
    report = json.loads(r.stdout)
    assert abs(report["parameters"] - 3000) < 600 and report["success"]["queries"] == 4
    assert read_checkpoint(model)["method"] == "ntfields"
    code, stdout, _ = run(["plan", tiny["map"], "--planner", "ntfields", "--model", model, "--robot-radius", 0.1,
                           "--queries", 3], capsys)
    assert code == 0 and "ntfields: " in stdout and "/3 valid" in stdout
    code, _, err = run(["plan", tiny["map"], "--planner", "fbnt", "--model", model, "--robot-radius", 0.1,
                        "--queries", 1], capsys)
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1 and "the fbnt planner needs a field trained with" in lines[0], err
    code, stdout, _ = run(["bench", tiny["map"], "--planners", "fbnt,ntfields", "--model", trained[1], model,
                           "--robot-radius", 0.1, "--queries", 2, "--out", tiny["dir"] / "bench2"], capsys)
    assert code == 0 and "| ntfields |" in stdout and "| fbnt |" in stdout


def _default_sigint() -> None:
    """In the child before the exec: SIGINT back to its default, so Python installs its handler. A test runner
    started in the background of a non-interactive shell ignores SIGINT (POSIX), and children inherit that."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _catches_sigint(pid: int) -> bool:
    """True once the command's Python has installed its SIGINT handler (bit 2 of SigCgt in /proc/PID/status),
    after the exec (before it, the forked child still has the test runner's handlers)."""
    try:
        if b"fbnt_ompl.cli" not in Path(f"/proc/{pid}/cmdline").read_bytes():
            return False
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("SigCgt:"):
                return bool(int(line.split()[1], 16) & (1 << (signal.SIGINT - 1)))
    except FileNotFoundError:
        pass
    return False


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")
def test_ctrl_c_in_the_first_epoch_keeps_an_existing_model(tiny, tmp_path):
    model = tmp_path / "keep.pt"
    model.write_bytes(b"a trained model the user wants to keep")
    digest = hashlib.sha256(model.read_bytes()).hexdigest()
    slow = tiny_field_config(tmp_path / "slow.yaml", pairs=3_000_000, epochs=50)  # the first epoch takes long
    p = subprocess.Popen([sys.executable, "-m", "fbnt_ompl.cli", "-v", "train", tiny["map"], "-o", model,
                          "--config", slow, "--robot-radius", "0.1", "--no-progress"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    try:
        for line in p.stderr:  # the trainer logs this line as its first epoch starts
            if "training:" in line and "epochs of" in line:
                break
        time.sleep(0.5)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
    finally:
        p.kill()
    assert p.returncode in INTERRUPTED, err[-2000:]
    assert "Traceback" not in err and "fbnt-ompl: interrupted" in err
    assert hashlib.sha256(model.read_bytes()).hexdigest() == digest
    assert not list(tmp_path.glob("*.tmp")) and not list(tmp_path.glob(".keep.pt.*"))


def _in_main(pid: int) -> bool:
    """True once the command runs inside ``main`` (it maps libompl there: the CLI module imports nothing heavy
    at its top, so before this only CPython's start-up and two small modules run)."""
    try:
        return "libompl" in Path(f"/proc/{pid}/maps").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return False


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("delay", [0.0, 0.3, 1.0])
def test_ctrl_c_at_start_up_is_one_line_and_130(delay):
    p = subprocess.Popen([sys.executable, "-m", "fbnt_ompl.cli", "plan", "small_house", "--planner", "rrtconnect",
                          "--queries", "500"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=_default_sigint)
    try:
        t0 = time.monotonic()
        while not (_catches_sigint(p.pid) and _in_main(p.pid)) and time.monotonic() - t0 < 60:
            time.sleep(0.002)
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
    finally:
        p.kill()
    assert p.returncode in INTERRUPTED, err
    assert "Traceback" not in err
    assert [line for line in err.splitlines() if line.strip()] == ["fbnt-ompl: interrupted"]


def test_demo_end_to_end(tmp_path):
    out = tmp_path / "demo"
    r = subprocess.run([sys.executable, "-m", "fbnt_ompl.cli", "demo", "--queries", "2", "--time-limit", "2",
                        "--out", out], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = {line.split("|")[1].strip() for line in r.stdout.splitlines() if line.startswith("| ") and "/2 |" in line}
    assert rows == {"fbnt+raw", "fbnt", "fbnt+repair", "rrtconnect", "rrtconnect+refine", "lazyprm",
                    "lazyprm+refine", "fmm", "fmm+refine", "gridastar", "gridastar+refine"}, r.stdout
    assert "| gridastar costmap build [s] |" in r.stdout
    assert (out / "summary.md").exists() and list(out.glob("*.db"))


# ---- one smoke test per option, each checking the option's effect ----

def _records(path: Path) -> list[dict]:
    return json.loads(path.read_text())


def test_cell_size_scales_a_moving_ai_map(tmp_path, capsys):
    for cs in (1, 2):
        code, _, _ = run(["queries", "room-32-32-4", "--cell-size", cs, "-n", 3, "-o", tmp_path / f"q{cs}.json"],
                         capsys)
        assert code == 0
    q1, q2 = np.array(_records(tmp_path / "q1.json")), np.array(_records(tmp_path / "q2.json"))
    assert q1.max() <= 32 < q2.max() <= 64


def test_slice_height_plans_in_a_mesh(tmp_path, capsys):
    import trimesh

    from fbnt_ompl.core.maps import load_map

    floor = trimesh.creation.box(extents=(4.0, 3.0, 0.1))
    floor.apply_translation((2.0, 1.5, 0.05))
    pillar = trimesh.creation.box(extents=(0.4, 0.4, 2.0))
    pillar.apply_translation((2.0, 1.5, 1.0))
    post = trimesh.creation.box(extents=(0.1, 0.1, 2.0))  # a corner post: both meshes reach z = 1 m
    post.apply_translation((3.9, 2.9, 1.0))
    trimesh.util.concatenate([floor, post]).export(tmp_path / "floor.stl")
    trimesh.util.concatenate([floor, post, pillar]).export(tmp_path / "pillar.stl")
    empty = load_map(str(tmp_path / "floor.stl"), slice_height=1.0)
    world = load_map(str(tmp_path / "pillar.stl"), slice_height=1.0)
    assert world.dim == 2 and abs(empty.free_area - world.free_area - 0.16) < 0.05  # the pillar's cross-section
    code, out, _ = run(["plan", tmp_path / "pillar.stl", "--slice-height", 1.0, "--planner", "rrtconnect",
                        "--start", 0.5, 1.5, "--goal", 3.5, 1.5, "--time-limit", 2], capsys)
    assert code == 0 and "1/1 valid" in out


def test_unknown_free_opens_unknown_cells(tmp_path, capsys):
    from fbnt_ompl.core.maps import load_map

    img = np.full((30, 40), 254, np.uint8)
    img[:, 18:22] = 205  # an unknown band across the map
    (tmp_path / "u.pgm").write_bytes(b"P5\n40 30\n255\n" + img.tobytes())
    (tmp_path / "u.yaml").write_text("image: u.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    closed = load_map(str(tmp_path / "u.yaml"))
    opened = load_map(str(tmp_path / "u.yaml"), unknown_is_free=True)
    assert opened.free_area > closed.free_area + 0.9 * 0.4 * 3.0 - 1e-6
    code, out, _ = run(["plan", tmp_path / "u.yaml", "--unknown-free", "--planner", "rrtconnect",
                        "--start", 0.5, 1.5, "--goal", 3.5, 1.5, "--time-limit", 2], capsys)
    assert code == 0 and "1/1 valid" in out


def test_plot_draws_the_paths(tmp_path, capsys):
    code, _, _ = run(["plan", "room-32-32-4", "--planner", "rrtconnect", "--queries", 2, "--plot",
                      tmp_path / "p.png", "--time-limit", 2], capsys)
    assert code == 0 and (tmp_path / "p.png").read_bytes()[:8] == PNG


def test_plot_with_a_field_draws_its_contours(tmp_path, capsys):
    code, _, _ = run(["plan", "small_house", "--planner", "fbnt", "--model", HOUSE_MODEL, "--queries", 2, "--plot",
                      tmp_path / "f.png"], capsys)
    assert code == 0 and (tmp_path / "f.png").stat().st_size > 10_000


def test_repair_keeps_every_path_valid(tmp_path, capsys):
    out = tmp_path / "r.json"
    code, _, _ = run(["plan", "small_house", "--planner", "fbnt", "--model", HOUSE_MODEL, "--repair", "--queries", 5,
                      "--seed", 4, "--json", out], capsys)
    assert code == 0 and all(r["valid"] for r in _records(out))


def test_force_uses_a_model_of_another_map(tmp_path, capsys):
    code, _, err = run(["plan", "cabin", "--planner", "fbnt", "--model", HOUSE_MODEL, "--queries", 1], capsys)
    assert code == 2 and "--force" in err
    code, out, err = run(["plan", "cabin", "--planner", "fbnt", "--model", HOUSE_MODEL, "--force", "--queries", 1,
                          "--json", tmp_path / "f.json"], capsys)
    assert code == 0 and len(_records(tmp_path / "f.json")) == 1


def test_heuristic_scale_reaches_the_objective(tmp_path, capsys):
    for scale in ("0.5", "auto"):
        out = tmp_path / f"h{scale}.json"
        code, _, _ = run(["plan", "small_house", "--planner", "aitstar", "--heuristic", "fbnt", "--model", HOUSE_MODEL,
                          "--heuristic-scale", scale, "--queries", 1, "--time-limit", 0.5, "--json", out], capsys)
        assert code == 0 and len(_records(out)) == 1


@pytest.mark.parametrize("planner,heuristic", [("bitstar", "fbnt-seed"), ("eitstar", "fbnt-estimate")])
def test_field_ways_for_optimising_planners_are_one_flag(tmp_path, capsys, planner, heuristic):
    out = tmp_path / "w.json"
    code, _, _ = run(["plan", "small_house", "--planner", planner, "--heuristic", heuristic, "--model", HOUSE_MODEL,
                      "--objective", "time", "--queries", 1, "--time-limit", 1, "--json", out], capsys)
    assert code == 0 and all(r["valid"] for r in _records(out))
    code, _, err = run(["plan", "small_house", "--planner", "rrtconnect", "--heuristic", heuristic, "--model",
                        HOUSE_MODEL, "--queries", 1], capsys)
    assert code == 2 and "does not take the learned heuristic" in err


def test_no_refine_returns_the_descent_paths(tmp_path, capsys):
    """The same queries with and without refinement: both valid, the refined paths no slower under the TSDF speed
    and, over ten queries of the house, faster."""
    from fbnt_ompl.core.maps import load_map
    from fbnt_ompl.evaluate.quality import path_time
    from fbnt_ompl.field.config import SpeedConfig

    world, times = load_map("small_house"), {}
    for flag in ([], ["--no-refine"]):
        out = tmp_path / f"r{len(flag)}.json"
        code, _, _ = run(["plan", "small_house", "--planner", "fbnt", "--model", HOUSE_MODEL, "--queries", 10,
                          "--json", out] + flag, capsys)
        recs = _records(out)
        assert code == 0 and all(r["valid"] for r in recs)
        times[bool(flag)] = np.array([path_time(world, 0.2, SpeedConfig(), np.array(r["path"])) for r in recs])
    assert np.all(times[False] <= times[True] * (1 + 1e-6)) and times[False].sum() < times[True].sum()


def test_fmm_speed_changes_the_paths(tmp_path, capsys):
    lengths = {}
    for speed in ("tsdf", "unit"):
        out = tmp_path / f"{speed}.json"
        code, _, _ = run(["plan", "small_house", "--planner", "fmm", "--fmm-speed", speed, "--queries", 3, "--seed", 1,
                          "--json", out], capsys)
        assert code == 0
        recs = _records(out)
        assert all(r["valid"] for r in recs)
        lengths[speed] = sum(r["length"] for r in recs)
    assert lengths["unit"] < lengths["tsdf"]  # unit speed takes the shortest way, TSDF keeps off the walls


def test_refine_makes_any_planners_paths_no_slower(tmp_path, capsys):
    """plan --refine on RRTConnect and grid A*: the same queries' paths refined are valid and, under the TSDF speed,
    each no slower than the raw one (grid A*, deterministic) and faster over five queries."""
    from fbnt_ompl.core.maps import load_map
    from fbnt_ompl.evaluate.quality import path_time
    from fbnt_ompl.field.config import SpeedConfig

    world = load_map("small_house")
    for planner in ("gridastar", "rrtconnect"):
        times = {}
        for flag in ([], ["--refine"]):
            out = tmp_path / f"{planner}{len(flag)}.json"
            code, stdout, _ = run(["plan", "small_house", "--planner", planner, "--queries", 5, "--json", out] + flag,
                                  capsys)
            recs = _records(out)
            assert code == 0 and all(r["valid"] for r in recs), stdout
            times[bool(flag)] = np.array([path_time(world, 0.2, SpeedConfig(), np.array(r["path"])) for r in recs])
        if planner == "gridastar":
            assert np.all(times[True] <= times[False] * (1 + 1e-6))
        assert times[True].sum() < times[False].sum(), (planner, times)
    code, _, err = run(["plan", "small_house", "--planner", "gridastar", "--no-refine", "--queries", 1], capsys)
    assert code == 2 and "does not refine its paths unless --refine is given" in err


def test_scen_queries(tmp_path, capsys):
    lines = SCEN_32.read_text().splitlines()
    (tmp_path / "three.scen").write_text("\n".join(lines[:4]) + "\n")  # the version line and 3 scenarios
    out = tmp_path / "s.json"
    code, _, _ = run(["plan", "room-32-32-4", "--planner", "fmm", "--queries", tmp_path / "three.scen", "--json", out],
                     capsys)
    recs = _records(out)
    assert code == 0 and len(recs) == 3 and all(r["valid"] for r in recs)
    first = lines[1].split()  # bucket map w h sx sy gx gy optimal: cell corners, y down, at 1 m cells
    assert np.allclose(recs[0]["start"], [int(first[4]) + 0.5, 32 - int(first[5]) - 0.5]) or \
        np.allclose(recs[0]["start"], [int(first[4]) + 0.5, int(first[5]) + 0.5])


def test_bench_seed_changes_the_queries(tmp_path, capsys):
    starts = []
    for seed in (1, 2):
        out = tmp_path / f"b{seed}"
        code, _, _ = run(["bench", "room-32-32-4", "--planners", "fmm", "--queries", 2, "--seed", seed,
                          "--time-limit", 5, "--out", out], capsys)
        assert code == 0
        runs = json.loads((out / "runs.json").read_text())
        assert len(runs) == 2 and all(r["valid"] for r in runs)
        starts.append([r["path"][0] for r in runs])
    assert not np.allclose(starts[0], starts[1])


def test_validate_exit_codes(tmp_path, capsys):
    good = tmp_path / "good.json"
    code, _, _ = run(["plan", "room-32-32-4", "--planner", "fmm", "--queries", 1, "--json", good], capsys)
    assert code == 0
    code, out, _ = run(["validate", "room-32-32-4", good], capsys)
    assert code == 0 and "1/1 paths valid" in out
    rec = _records(good)[0]
    rec["path"] = [rec["start"], rec["goal"]]  # a straight line across the rooms
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps([rec]))
    code, out, _ = run(["validate", "room-32-32-4", bad], capsys)
    assert code == 1 and "0/1 paths valid" in out


def test_show_and_plan_plot_draw_a_3d_mesh_map(tmp_path, capsys):
    """A 3D map's first look is a figure, not an error: its horizontal sections, with the paths for plan --plot."""
    import trimesh

    floor = trimesh.creation.box(extents=(4.0, 3.0, 0.1))
    floor.apply_translation((2.0, 1.5, 0.05))
    pillar = trimesh.creation.box(extents=(0.4, 0.4, 2.0))
    pillar.apply_translation((2.0, 1.5, 1.0))
    post = trimesh.creation.box(extents=(0.1, 0.1, 2.0))
    post.apply_translation((3.9, 2.9, 1.0))
    trimesh.util.concatenate([floor, post, pillar]).export(tmp_path / "room.obj")
    code, out, _ = run(["show", tmp_path / "room.obj", "-o", tmp_path / "show.png"], capsys)
    assert code == 0 and (tmp_path / "show.png").read_bytes()[:8] == PNG
    code, out, _ = run(["plan", tmp_path / "room.obj", "--planner", "rrtconnect", "--start", 0.5, 1.5, 1.0,
                        "--goal", 3.5, 1.5, 1.0, "--time-limit", 2, "--plot", tmp_path / "plan.png"], capsys)
    assert code == 0 and "1/1 valid" in out and (tmp_path / "plan.png").read_bytes()[:8] == PNG
