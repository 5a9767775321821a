"""Every ``fbnt-ompl`` command the README shows runs as shown: exit 0, and where it plans, every query solved.

The commands are read from the README's code blocks and run in order in a scratch folder (later ones read what
earlier ones wrote: ``q.json``, ``paths.json``, ``ntf.pt``), each made fast by the rewrites in :data:`FAST`: a
large map's example runs on the small house, numbers of queries shrink (time limits stay: a plan must solve within the limit shown), trainings get a CPU budget
of seconds, and the sweeps run copies of their specs with the same stages at that size. ``models/`` there holds
copies of the shipped checkpoints; trainings write to ``trained/``, so no command replaces a shipped model.

The README's layout table is checked against the tree: every path it names exists, and every subpackage of
``fbnt_ompl`` (and module at its top) has a row.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

SMALL = "small_house"
"""The shipped map the examples of larger maps run on."""

FAST = (
    (r"\bwillow_garage\b", SMALL),
    (r"--queries (\d+)", "--queries 3"),
    (r" -n \d+", " -n 5"),
    (r"--time-budget \S+", "--time-budget 3"),
)
"""``(pattern, replacement)`` applied to every command, in order."""

ADDED = {
    "train": "--time-budget 3 --report-queries 5 --no-progress",
    "diagnose": "--queries 5",
    "bench": "--time-limit 2",
}
"""Flags added to a command that does not give them (the flag's name is the first word)."""

SWEEP_MAPS = {"models.yaml": SMALL, "paper_gibson.yaml": "auburn", "paper_realworld.yaml": "depot"}
"""The map each shipped sweep runs on here (``--maps``)."""


def readme_commands(text: str) -> list[str]:
    """The ``fbnt-ompl`` lines of ``text``'s fenced code blocks, without their trailing comments."""
    out, inside = [], False
    for line in text.splitlines():
        if line.startswith("```"):
            inside = not inside
            continue
        if inside and line.startswith("fbnt-ompl "):
            out.append(line.split(" #")[0].strip())
    return out


def fast_variant(command: str) -> str:
    """``command`` at test size (:data:`FAST`, :data:`ADDED`; trainings write to ``trained/``)."""
    for pattern, repl in FAST:
        command = re.sub(pattern, repl, command)
    words = command.split()
    name = words[1]
    for flag in ADDED.get(name, "").split(" --"):
        flag = flag if flag.startswith("--") else "--" + flag
        if flag != "--" and flag.split()[0] not in words:
            command += " " + flag
    if name == "train":
        command = re.sub(r"-o models/", "-o trained/", command)
    if name == "sweep" and "--maps" not in words:
        command += f" --maps {SWEEP_MAPS[Path(words[2]).name]}"
    return command


def tiny_spec(spec: dict) -> dict:
    """A shipped sweep spec at test size: trainings of 3 CPU s, 3 queries, and no output under ``models/``."""
    spec = dict(spec)
    if "train" in spec:
        train = dict(spec["train"])
        train["configs"] = {name: {**(cfg or {}), "time_budget": 3} for name, cfg in train["configs"].items()}
        train["report_queries"] = 3
        train["output"] = str(train.get("output", "")).replace("../models/", "../trained/") or train.pop("output")
        spec["train"] = train
    if "bench" in spec:
        spec["bench"] = {**spec["bench"], "queries": 3, "time_limit": 2, "shard_size": 3}
    return spec


def scratch(tmp: Path) -> Path:
    """A folder to run the README in: the repository's maps, copies of the shipped checkpoints, tiny sweeps."""
    (tmp / "maps").symlink_to(ROOT / "maps")
    (tmp / "models").mkdir()
    for name in {SMALL, *SWEEP_MAPS.values()}:
        shutil.copy(ROOT / "models" / f"{name}.pt", tmp / "models")
    (tmp / "sweeps").mkdir()
    for name in SWEEP_MAPS:
        spec = yaml.safe_load((ROOT / "sweeps" / name).read_text())
        (tmp / "sweeps" / name).write_text(yaml.safe_dump(tiny_spec(spec)))
    return tmp


def test_readme_lists_the_commands():
    commands = readme_commands(README.read_text())
    names = {c.split()[1] for c in commands}
    assert {"maps", "show", "queries", "plan", "validate", "train", "diagnose", "bench", "sweep"} <= names


def test_fast_variant_rewrites():
    assert fast_variant("fbnt-ompl plan willow_garage --planner aitstar --model models/willow_garage.pt "
                        "--queries 30 --time-limit 5") == (
        "fbnt-ompl plan small_house --planner aitstar --model models/small_house.pt --queries 3 --time-limit 5")
    assert fast_variant("fbnt-ompl plan small_house --queries q.json") == "fbnt-ompl plan small_house --queries q.json"
    assert fast_variant("fbnt-ompl train small_house -o models/small_house.pt") == (
        "fbnt-ompl train small_house -o trained/small_house.pt --time-budget 3 --report-queries 5 --no-progress")
    assert fast_variant("fbnt-ompl sweep sweeps/models.yaml") == "fbnt-ompl sweep sweeps/models.yaml --maps small_house"
    spec = tiny_spec({"train": {"configs": {"default": {}}, "output": "../models/{map}.pt"},
                      "bench": {"queries": 200, "time_limit": 10}})
    assert spec["train"]["configs"] == {"default": {"time_budget": 3}}
    assert spec["train"]["output"] == "../trained/{map}.pt"
    assert spec["bench"]["queries"] == 3


def solved_counts(stdout: str) -> list[tuple[int, int]]:
    """``(valid, queries)`` of each ``PLANNER: k/n valid`` line of ``plan``'s output."""
    return [(int(k), int(n)) for k, n in re.findall(r"(\d+)/(\d+) valid", stdout)]


def test_readme_commands_run(tmp_path):
    cwd = scratch(tmp_path)
    commands = [fast_variant(c) for c in readme_commands(README.read_text())]
    for command in commands:
        words = command.split()
        r = subprocess.run([sys.executable, "-m", "fbnt_ompl.cli", *words[1:]], cwd=cwd, capture_output=True,
                           text=True, timeout=600)
        assert r.returncode == 0, (command, r.stdout[-2000:], r.stderr[-3000:])
        if words[1] == "plan":
            counts = solved_counts(r.stdout)
            assert counts and all(k == n for k, n in counts), (command, r.stdout[-2000:])
    assert (cwd / "paths.json").is_file() and (cwd / "bench_out").is_dir()
    for copy in (cwd / "models").glob("*.pt"):  # no command wrote over a checkpoint it was given
        assert copy.read_bytes() == (ROOT / "models" / copy.name).read_bytes(), copy.name
    assert sorted(p.name for p in (cwd / "trained").glob("*.pt")) == [f"{SMALL}.pt"]


def layout_rows(text: str) -> list[tuple[str, str]]:
    """``(path cell, description cell)`` of each row of the README's "## Layout" table."""
    section = text.split("\n## Layout\n", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        if line.startswith("| `"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            rows.append((cells[0], cells[1] if len(cells) > 1 else ""))
    return rows


PATH_NAME = re.compile(r"`([\w.-]+(?:/[\w.-]+)*(?:\.(?:py|yaml|md)|/))`")
"""A backticked name that is a path: a file of the repository's kinds, or a folder (ending in ``/``)."""


def test_layout_names_only_paths_that_exist():
    """Every path of the layout table exists: the first column from the repository's root, and the files its
    description names inside a folder row (``geodesic.py`` of ``fbnt_ompl/core/``; ``tests/fixtures/`` from the
    root)."""
    rows = layout_rows(README.read_text())
    assert rows, "README.md has no layout table"
    missing = []
    for first, what in rows:
        paths = re.findall(r"`([^`]+)`", first)
        assert paths, f"layout row without a path: {first!r}"
        for path in paths:
            if not (ROOT / path).exists():
                missing.append(path)
            if path.endswith("/"):
                for name in PATH_NAME.findall(what):
                    target = ROOT / name if "/" in name.rstrip("/") else ROOT / path / name
                    if not target.exists():
                        missing.append(f"{name} (in the row of {path})")
    assert not missing, f"the README's layout names paths that do not exist: {missing}"


def test_layout_lists_every_subpackage():
    """Every subpackage of fbnt_ompl (a folder with ``__init__.py``) and every module at its top has a row."""
    listed = {p.rstrip("/") for first, _ in layout_rows(README.read_text()) for p in re.findall(r"`([^`]+)`", first)}
    package = ROOT / "fbnt_ompl"
    layers = [p.parent for p in package.rglob("__init__.py") if p.parent != package]
    layers += [p for p in package.glob("*.py") if p.name != "__init__.py"]
    missing = sorted(p.relative_to(ROOT).as_posix() for p in layers if p.relative_to(ROOT).as_posix() not in listed)
    assert not missing, f"the README's layout table has no row for {missing}"
