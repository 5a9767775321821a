"""A catalogue of bad and hostile input to every sub-command: exit code 2, one line naming the value or file,
no traceback, and nothing already on disk lost. Run in-process through ``fbnt_ompl.cli.commands.main`` (fast); a few
cases run as a subprocess to also catch crashes below Python (a segfault is a negative return code)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from fbnt_ompl.cli.commands import main
from fbnt_ompl.core.maps.ros import save_ros_map
from fbnt_ompl.core.world import GridWorld

ROOT = Path(__file__).resolve().parents[2]
HOUSE_MODEL = ROOT / "models" / "small_house.pt"


def run(argv, capsys) -> tuple[int, list[str]]:
    """Exit code and the non-empty stderr lines of ``fbnt-ompl ARGV`` run in this process."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse errors
        code = exc.code
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    return code, [line for line in err.splitlines() if line.strip()]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A tiny ROS map, broken variants of it, and broken query, path, config and model files."""
    d = tmp_path_factory.mktemp("bad")
    occ = np.zeros((40, 30), bool)
    occ[18:22, :20] = True  # a wall from the lower border
    save_ros_map(GridWorld(occ, 0.1, np.zeros(2), name="tiny"), d / "tiny.yaml")
    base = (d / "tiny.yaml").read_text()

    def ros_variant(name: str, old: str, new: str) -> str:
        text = base.replace(old, new)
        assert text != base, (old, base)
        (d / f"{name}.yaml").write_text(text)
        return str(d / f"{name}.yaml")

    f = {"dir": d, "map": str(d / "tiny.yaml")}
    import trimesh

    trimesh.creation.box(extents=(1.0, 1.0, 1.0)).export(d / "cube.obj")  # a 3D map: a closed box
    f["cube_obj"] = str(d / "cube.obj")
    res_line = next(line for line in base.splitlines() if line.startswith("resolution"))
    origin_line = next(line for line in base.splitlines() if line.startswith("origin"))
    f["res_inf"] = ros_variant("res_inf", res_line, "resolution: .inf")
    f["res_nan"] = ros_variant("res_nan", res_line, "resolution: .nan")
    f["res_zero"] = ros_variant("res_zero", res_line, "resolution: 0")
    f["origin_nan"] = ros_variant("origin_nan", origin_line, "origin: [.nan, 0.0, 0.0]")
    f["origin_huge"] = ros_variant("origin_huge", origin_line, "origin: [1.0e+308, 0.0, 0.0]")
    f["yaw_nan"] = ros_variant("yaw_nan", origin_line, "origin: [0.0, 0.0, .nan]")
    f["no_image"] = ros_variant("no_image", "image:", "imagefile:")
    (d / "malformed.yaml").write_text("image: [unclosed\n")
    f["malformed"] = str(d / "malformed.yaml")
    (d / "empty.map").write_text("")
    f["empty_map"] = str(d / "empty.map")
    (d / "garbage.stl").write_bytes(os.urandom(400))
    f["garbage_stl"] = str(d / "garbage.stl")
    (d / "bin.scen").write_bytes(bytes(range(256)) * 2)
    f["bin_scen"] = str(d / "bin.scen")
    (d / "empty.scen").write_text("version 1\n")
    f["empty_scen"] = str(d / "empty.scen")

    def js(name: str, data) -> str:
        (d / name).write_text(json.dumps(data) if not isinstance(data, str) else data)
        return str(d / name)

    f["q_nums"] = js("q_nums.json", [1, 2, 3, 4])
    f["q_dictnums"] = js("q_dictnums.json", [{"start": 1, "goal": 2}])
    f["q_mixed"] = js("q_mixed.json", [[0.5, 0.5, 3.5, 0.5], {"a": 1}])
    f["q_text"] = js("q_text.json", "not json at all")
    f["q_empty"] = js("q_empty.json", [])
    f["q_width"] = js("q_width.json", [[0.5, 0.5, 3.5]])
    f["q_strings"] = js("q_strings.json", [["a", "b", "c", "d"]])
    f["q_wall"] = js("q_wall.json", [[2.0, 0.5, 3.5, 0.5]])  # start inside the wall
    f["q_outside"] = js("q_outside.json", [[50.0, 0.5, 3.5, 0.5]])
    f["q_nan"] = js("q_nan.json", "[[NaN, 0.5, 3.5, 0.5]]")
    (d / "qdir").mkdir()
    f["qdir"] = str(d / "qdir")
    f["p_empty"] = js("p_empty.json", [])
    f["p_nan"] = js("p_nan.json", '[{"start": [NaN, NaN], "goal": [0.5, 2.5], "path": [[0.5, 0.5], [0.5, 2.5]]}]')
    f["p_3d"] = js("p_3d.json", [{"start": [0.5, 0.5, 0.5], "goal": [0.5, 2.5], "path": [[0.5, 0.5], [0.5, 2.5]]}])
    f["p_points"] = js("p_points.json", [["x", "y"]])
    f["p_number"] = js("p_number.json", 7)
    f["cfg_epochs"] = js("cfg_epochs.yaml", "train:\n  epochs: many\n")
    f["cfg_hidden"] = js("cfg_hidden.yaml", "model:\n  hidden: [wide, wide]\n")
    f["cfg_unknown"] = js("cfg_unknown.yaml", "train:\n  speed_of_light: 3\n")
    f["cfg_list"] = js("cfg_list.yaml", "- 1\n- 2\n")
    (d / "a_file").write_text("x")
    f["a_file"] = str(d / "a_file")
    (d / "garbage.pt").write_bytes(os.urandom(700))
    f["garbage_pt"] = str(d / "garbage.pt")
    (d / "empty.pt").write_bytes(b"")
    f["empty_pt"] = str(d / "empty.pt")

    class Hostile:
        def __reduce__(self):
            return (os.system, (f"touch {d / 'pwned'}",))

    torch.save({"format": "fbnt_ompl.field", "x": Hostile()}, d / "hostile.pt")
    f["hostile_pt"] = str(d / "hostile.pt")
    data = torch.load(HOUSE_MODEL, weights_only=True)
    torch.save({**data, "map": [1, 2, 3]}, d / "map_list.pt")
    f["map_list_pt"] = str(d / "map_list.pt")
    torch.save({**data, "state_dict": {"w": torch.zeros(3)}}, d / "wrong_weights.pt")
    f["wrong_weights_pt"] = str(d / "wrong_weights.pt")
    return f


M = "{map}"
PLAN = ["plan", M, "--planner", "rrtconnect"]
# (argv with {placeholders} from the files fixture, words the one-line message must contain)
CASES = {
    # maps
    "missing map file": (["show", "{dir}/nope.yaml", "-o", "{dir}/o.png"], ["nope.yaml"]),
    "unknown map name": (["plan", "no_such_map", "--planner", "rrtconnect", "--queries", 1], ["no_such_map"]),
    "resolution inf": (["plan", "{res_inf}", "--planner", "rrtconnect", "--queries", 1], ["resolution"]),
    "resolution nan": (["plan", "{res_nan}", "--planner", "rrtconnect", "--queries", 1], ["resolution"]),
    "resolution 0": (["plan", "{res_zero}", "--planner", "rrtconnect", "--queries", 1], ["resolution"]),
    "show resolution inf": (["show", "{res_inf}", "-o", "{dir}/o.png"], ["resolution"]),
    "show origin nan": (["show", "{origin_nan}", "-o", "{dir}/o.png"], ["origin"]),
    "origin nan": (["plan", "{origin_nan}", "--planner", "rrtconnect", "--queries", 1], ["origin"]),
    "origin 1e308": (["plan", "{origin_huge}", "--planner", "rrtconnect", "--queries", 1], ["origin"]),
    "yaw nan": (["plan", "{yaw_nan}", "--planner", "rrtconnect", "--queries", 1], ["yaw"]),
    "yaml without image": (["show", "{no_image}", "-o", "{dir}/o.png"], ["image"]),
    "malformed yaml": (["show", "{malformed}", "-o", "{dir}/o.png"], ["malformed.yaml"]),
    "empty .map": (["show", "{empty_map}", "-o", "{dir}/o.png"], ["empty.map"]),
    "garbage stl": (["show", "{garbage_stl}", "-o", "{dir}/o.png"], ["garbage.stl"]),
    "cell size inf": (["plan", "room-32-32-4", "--cell-size", "inf", "--planner", "rrtconnect", "--queries", 1],
                      ["cell size inf"]),
    "cell size 1e300": (["queries", "room-32-32-4", "--cell-size", "1e300", "-o", "{dir}/q.json"], ["cell size"]),
    "cell size nan": (["plan", "room-32-32-4", "--cell-size", "nan", "--planner", "rrtconnect", "--queries", 1],
                      ["cell size nan"]),
    "cell size 0": (["plan", "room-32-32-4", "--cell-size", "0", "--planner", "rrtconnect", "--queries", 1],
                    ["cell size 0"]),
    "cell size -1": (["show", "room-32-32-4", "--cell-size", "-1", "-o", "{dir}/o.png"], ["cell size -1"]),
    "slice height nan": (["show", M, "--slice-height", "nan", "-o", "{dir}/o.png"], ["slice-height"]),
    # numbers and options
    "time limit inf": (PLAN + ["--time-limit", "inf", "--queries", 1], ["time limit inf"]),
    "time limit 1e300": (PLAN + ["--time-limit", "1e300", "--queries", 1], ["time limit 1e300"]),
    "time limit 0": (PLAN + ["--time-limit", "0", "--queries", 1], ["time limit 0"]),
    "time limit text": (PLAN + ["--time-limit", "soon", "--queries", 1], ["soon"]),
    "bench time limit -1": (["bench", M, "--planners", "rrtconnect", "--time-limit", "-1", "--out", "{dir}/b"],
                            ["time limit -1"]),
    "robot radius 0": (PLAN + ["--robot-radius", "0", "--queries", 1], ["robot radius 0"]),
    "robot radius nan": (PLAN + ["--robot-radius", "nan", "--queries", 1], ["robot radius nan"]),
    "robot radius inf": (["queries", M, "--robot-radius", "inf", "-o", "{dir}/q.json"], ["robot radius inf"]),
    "guard inf": (["plan", M, "--planner", "fbnt", "--guard", "inf", "--queries", 1], ["guard inf"]),
    "guard -1": (["plan", M, "--planner", "fbnt", "--guard", "-1", "--queries", 1], ["guard -1"]),
    "heuristic scale inf": (PLAN + ["--heuristic-scale", "inf", "--queries", 1], ["heuristic scale inf"]),
    "heuristic scale 0": (["bench", M, "--heuristic-scale", "0", "--out", "{dir}/b"], ["heuristic scale 0"]),
    "seed -1": (PLAN + ["--seed", "-1", "--queries", 1], ["seed -1"]),
    "seed 10^20": (PLAN + ["--seed", str(10**20), "--queries", 1], ["seed"]),
    "seed 1.5": (["queries", M, "--seed", "1.5", "-o", "{dir}/q.json"], ["seed '1.5'"]),
    "queries 0": (PLAN + ["--queries", "0"], ["queries 0"]),
    "queries -3": (PLAN + ["--queries", "-3"], ["queries -3"]),
    "queries 10^11": (PLAN + ["--queries", "100000000000"], ["100000000000"]),
    "queries -n 0": (["queries", M, "-n", "0", "-o", "{dir}/q.json"], ["queries 0"]),
    "bench queries 0": (["bench", M, "--planners", "rrtconnect", "--queries", "0", "--out", "{dir}/b"],
                        ["queries 0"]),
    "demo queries 0": (["demo", "--queries", "0", "--out", "{dir}/d"], ["queries 0"]),
    "min separation -1": (["queries", M, "--min-separation", "-1", "-o", "{dir}/q.json"], ["min separation -1"]),
    "roadmap warm-up -1": (["plan", M, "--planner", "lazyprm", "--roadmap-warmup", "-1", "--queries", 1],
                           ["warm-up -1"]),
    "start without goal": (PLAN + ["--start", 0.5, 0.5], ["--goal"]),
    "start with 3 coordinates": (PLAN + ["--start", 0.5, 0.5, 0.5, "--goal", 3.5, 0.5], ["2 coordinates"]),
    "start nan": (PLAN + ["--start", "nan", 0.5, "--goal", 3.5, 0.5], ["finite"]),
    "start outside": (PLAN + ["--start", 50, 0.5, "--goal", 3.5, 0.5], ["outside the map"]),
    "start in a wall": (PLAN + ["--start", 2.0, 0.5, "--goal", 3.5, 0.5], ["in collision"]),
    "unknown planner": (["plan", M, "--planner", "astar", "--queries", 1], ["astar"]),
    "empty planner list": (["bench", M, "--planners", ",", "--out", "{dir}/b"], ["--planners"]),
    "planner twice": (["bench", M, "--planners", "rrtconnect,rrtconnect", "--out", "{dir}/b"], ["twice"]),
    "fbnt without a model": (["plan", M, "--planner", "fbnt", "--queries", 1], ["--model"]),
    # query files
    "queries file missing": (PLAN + ["--queries", "{dir}/nope.json"], ["nope.json", "not found"]),
    "queries file is a folder": (PLAN + ["--queries", "{qdir}"], ["qdir", "folder"]),
    "queries of numbers": (PLAN + ["--queries", "{q_nums}"], ["q_nums.json"]),
    "queries of dicts with numbers": (PLAN + ["--queries", "{q_dictnums}"], ["q_dictnums.json"]),
    "queries of mixed types": (PLAN + ["--queries", "{q_mixed}"], ["q_mixed.json", "item 1"]),
    "queries not JSON": (PLAN + ["--queries", "{q_text}"], ["q_text.json", "JSON"]),
    "queries empty list": (PLAN + ["--queries", "{q_empty}"], ["no queries"]),
    "queries of width 3": (PLAN + ["--queries", "{q_width}"], ["q_width.json"]),
    "queries of strings": (PLAN + ["--queries", "{q_strings}"], ["q_strings.json"]),
    "queries with a NaN": (PLAN + ["--queries", "{q_nan}"], ["finite"]),
    "binary .scen": (PLAN + ["--queries", "{bin_scen}"], ["bin.scen"]),
    "empty .scen": (PLAN + ["--queries", "{empty_scen}"], ["no queries"]),
    "plan: start in a wall from a file": (PLAN + ["--queries", "{q_wall}"], ["q_wall.json", "in collision"]),
    "bench: start in a wall from a file": (["bench", M, "--planners", "rrtconnect", "--queries", "{q_wall}",
                                            "--out", "{dir}/b"], ["in collision"]),
    "bench: start outside from a file": (["bench", M, "--planners", "rrtconnect", "--queries", "{q_outside}",
                                          "--out", "{dir}/b"], ["outside the map"]),
    # validate
    "validate an empty list": (["validate", M, "{p_empty}"], ["no paths"]),
    "validate a NaN start": (["validate", M, "{p_nan}"], ["start", "finite"]),
    "validate a 3D start": (["validate", M, "{p_3d}"], ["2 finite coordinates"]),
    "validate a folder": (["validate", M, "{qdir}"], ["folder"]),
    "validate a missing file": (["validate", M, "{dir}/nope.json"], ["not found"]),
    "validate not JSON": (["validate", M, "{q_text}"], ["JSON"]),
    "validate strings as points": (["validate", M, "{p_points}"], ["path 0"]),
    "validate a number": (["validate", M, "{p_number}"], ["expected a JSON list"]),
    # output paths, checked before any work
    "plan --json under /proc": (PLAN + ["--queries", 1, "--json", "/proc/x.json"], ["/proc/x.json"]),
    "plan --json is a folder": (PLAN + ["--queries", 1, "--json", "{dir}"], ["folder"]),
    "plan --plot under a file": (PLAN + ["--queries", 1, "--plot", "{a_file}/x.png"], ["a_file/x.png"]),
    "show -o under /proc": (["show", M, "-o", "/proc/x.png"], ["/proc/x.png"]),
    "show -o of an unknown figure format": (["show", M, "-o", "{dir}/map.xyz"], ["-o", "map.xyz", "'.xyz'", ".png, "]),
    "plan of a 3D map with a 2D start and goal": (["plan", "{cube_obj}", "--planner", "rrtconnect", "--start", 0.5,
                                                   0.5, "--goal", 0.6, 0.6], ["3 coordinates", "3D map"]),
    "show of a 3D map to an unknown figure format": (["show", "{cube_obj}", "-o", "{dir}/cube.xyz"],
                                                     ["-o", "cube.xyz", "'.xyz'"]),
    "plan --plot of an unknown figure format": (PLAN + ["--queries", 1, "--plot", "{dir}/paths.xyz"],
                                                ["--plot", "paths.xyz", "'.xyz'", ".svg"]),
    "queries -o under a file": (["queries", M, "-o", "{a_file}/q.json"], ["q.json"]),
    "bench --out is a file": (["bench", M, "--planners", "rrtconnect", "--out", "{a_file}"], ["not a folder"]),
    "bench --out under /proc": (["bench", M, "--planners", "rrtconnect", "--out", "/proc/b"], ["/proc/b"]),
    "train -o under /proc": (["train", M, "-o", "/proc/t.pt"], ["/proc/t.pt"]),
    "train -o is a folder": (["train", M, "-o", "{dir}"], ["folder"]),
    "demo --out under /proc": (["demo", "--out", "/proc/d", "--queries", 1], ["/proc/d"]),
    "diagnose --out is a file": (["diagnose", M, "--model", HOUSE_MODEL, "--out", "{a_file}"], ["not a folder"]),
    # checkpoints
    "model missing": (["plan", "small_house", "--planner", "fbnt", "--model", "{dir}/nope.pt", "--queries", 1],
                      ["nope.pt", "not found"]),
    "model is garbage": (["plan", "small_house", "--planner", "fbnt", "--model", "{garbage_pt}", "--queries", 1],
                         ["not a fbnt_ompl checkpoint"]),
    "model is empty": (["plan", "small_house", "--planner", "fbnt", "--model", "{empty_pt}", "--queries", 1],
                       ["not a fbnt_ompl checkpoint"]),
    "model is hostile": (["plan", "small_house", "--planner", "fbnt", "--model", "{hostile_pt}", "--queries", 1],
                         ["not a fbnt_ompl checkpoint", "unsafe"]),
    "model's map is a list": (["plan", "small_house", "--planner", "fbnt", "--model", "{map_list_pt}",
                               "--queries", 1], ["'map'", "list"]),
    "model's weights do not fit": (["plan", "small_house", "--planner", "fbnt", "--model", "{wrong_weights_pt}",
                                    "--queries", 1], ["inconsistent checkpoint"]),
    "model is a folder": (["plan", "small_house", "--planner", "fbnt", "--model", "{dir}", "--queries", 1],
                          ["folder"]),
    "model of another map": (["plan", "cabin", "--planner", "fbnt", "--model", HOUSE_MODEL, "--queries", 1],
                             ["--force"]),
    "model for another radius": (["plan", "small_house", "--planner", "fbnt", "--model", HOUSE_MODEL,
                                  "--robot-radius", 0.3, "--queries", 1], ["robot radius", "--force"]),
    # training configuration
    "config epochs: many": (["train", M, "-o", "{dir}/t.pt", "--config", "{cfg_epochs}"], ["epochs 'many'"]),
    "config hidden as strings": (["train", M, "-o", "{dir}/t.pt", "--config", "{cfg_hidden}"], ["hidden"]),
    "config unknown setting": (["train", M, "-o", "{dir}/t.pt", "--config", "{cfg_unknown}"], ["speed_of_light"]),
    "config a list": (["train", M, "-o", "{dir}/t.pt", "--config", "{cfg_list}"], ["expected a mapping"]),
    "config missing": (["train", M, "-o", "{dir}/t.pt", "--config", "{dir}/nope.yaml"], ["nope.yaml"]),
    "hidden 0,0": (["train", M, "-o", "{dir}/t.pt", "--hidden", "0,0"], ["--hidden"]),
    "epochs -1": (["train", M, "-o", "{dir}/t.pt", "--epochs", "-1"], ["epochs -1"]),
    "subdomains 0x3": (["train", M, "-o", "{dir}/t.pt", "--subdomains", "0x3"], ["--subdomains"]),
    "train seed -1": (["train", M, "-o", "{dir}/t.pt", "--seed", "-1"], ["seed -1"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_one_line_and_exit_2(case, files, capsys):
    argv, words = CASES[case]
    argv = [a.format(**files) if isinstance(a, str) else a for a in argv]
    before = sorted(p.name for p in files["dir"].iterdir())
    code, lines = run(argv, capsys)
    assert code == 2, (case, code, lines)
    assert len(lines) == 1 and lines[0].startswith("fbnt-ompl: error: "), lines
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert sorted(p.name for p in files["dir"].iterdir()) == before  # nothing written, nothing removed
    assert not (files["dir"] / "pwned").exists()  # the hostile pickle never ran


@pytest.mark.parametrize("argv", [["show", M, "-o", "{dir}/map.xyz"],
                                  ["plan", M, "--planner", "rrtconnect", "--queries", "500", "--plot", "{dir}/p.xyz"]])
def test_a_figure_format_is_refused_before_the_map_is_read(argv, files, capsys, monkeypatch):
    import fbnt_ompl.cli.commands as cli

    def no_work(args):
        raise AssertionError("the map was read before the figure path was checked")

    monkeypatch.setattr(cli, "load_map_from_args", no_work)
    code, lines = run([a.format(**files) for a in argv], capsys)
    assert code == 2 and len(lines) == 1 and "'.xyz' is not a format matplotlib writes" in lines[0], lines


def test_the_catalogue_is_large():
    assert len(CASES) >= 60


@pytest.mark.parametrize("argv", [["plan", "room-32-32-4", "--cell-size", "1e300", "--planner", "rrtconnect",
                                   "--queries", "1"], ["plan", "{res_inf}", "--planner", "rrtconnect", "--queries", "1"],
                                  ["plan", "{origin_huge}", "--planner", "rrtconnect", "--queries", "1"]])
def test_no_crash_below_python(argv, files):
    """Values that once crashed FCL (a segfault, exit 139) are refused in a real process."""
    argv = [a.format(**files) for a in argv]
    r = subprocess.run([sys.executable, "-m", "fbnt_ompl.cli", *argv], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("fbnt-ompl: error: "), r.stderr


def test_internal_errors_have_their_own_code(monkeypatch, capsys):
    import fbnt_ompl.cli.commands as cli

    def broken(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(cli, "cmd_maps", broken)
    code, lines = run(["maps"], capsys)
    assert code == cli.EXIT_INTERNAL == 3 and cli.EXIT_INPUT == 2 and cli.EXIT_SOME_FAILED == 1
    assert len(lines) == 1 and "internal error: ZeroDivisionError: a bug" in lines[0] and "--debug" in lines[0]


def test_decompression_bomb_is_bad_input(files, monkeypatch, capsys):
    import PIL.Image

    monkeypatch.setattr(PIL.Image, "MAX_IMAGE_PIXELS", 100)  # the tiny map's 1,200 cells count as huge
    code, lines = run(["show", files["map"], "-o", files["dir"] / "o.png"], capsys)
    assert code == 2 and len(lines) == 1 and "large" in lines[0], lines


def test_written_files_respect_the_umask(files, tmp_path, capsys):
    old = os.umask(0o022)
    try:
        code, _ = run(["queries", files["map"], "-n", 2, "-o", tmp_path / "q.json"], capsys)
    finally:
        os.umask(old)
    assert code == 0
    assert (tmp_path / "q.json").stat().st_mode & 0o777 == 0o644
