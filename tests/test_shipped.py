"""Where the shipped maps and checkpoints are found: data directory, package data (wheel), checkout."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import fbnt_ompl.core.shipped as data
from fbnt_ompl.core.maps.registry import SHIPPED

ROOT = Path(__file__).resolve().parents[1]


def test_environment_overrides(monkeypatch, tmp_path):
    monkeypatch.setenv("FBNT_OMPL_DATA", str(tmp_path))
    monkeypatch.delenv("FBNT_MAPS_DIR", raising=False)
    assert data.data_dir("models") == tmp_path / "models"
    assert data.data_dir("maps") == tmp_path / "maps"
    monkeypatch.setenv("FBNT_MAPS_DIR", str(tmp_path / "mine"))
    assert data.data_dir("maps") == tmp_path / "mine"
    with pytest.raises(ValueError, match="expected one of maps, models"):
        data.data_dir("weights")


def test_package_data_comes_before_the_checkout(monkeypatch, tmp_path):
    monkeypatch.delenv("FBNT_OMPL_DATA", raising=False)
    monkeypatch.delenv("FBNT_MAPS_DIR", raising=False)
    pkg = tmp_path / "fbnt_ompl"
    (tmp_path / "models").mkdir(parents=True)
    pkg.mkdir()
    monkeypatch.setattr(data, "_PACKAGE", pkg)
    assert data.data_dir("models") == tmp_path / "models"  # a checkout: the folder next to the package
    (pkg / "_data" / "models").mkdir(parents=True)
    assert data.data_dir("models") == pkg / "_data" / "models"  # a wheel install: its package data


def test_the_wheel_carries_every_shipped_map_and_model(tmp_path):
    """``pip wheel .`` packs maps/ and models/ as package data, so an installed wheel finds them anywhere."""
    src = tmp_path / "src"  # a copy, so the build leaves nothing in the checkout and sees no stale build/
    for name in ("pyproject.toml", "setup.py", "README.md"):
        src.mkdir(exist_ok=True)
        shutil.copy2(ROOT / name, src / name)
    for name in ("fbnt_ompl", "maps", "models"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "_data"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(tmp_path)], check=True, cwd=tmp_path, capture_output=True)
    wheel = next(tmp_path.glob("fbnt_ompl-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    for m in SHIPPED:
        assert f"fbnt_ompl/_data/maps/{m.path}" in names, m.name
    models = sorted(p.name for p in (ROOT / "models").glob("*.pt"))
    assert models and all(f"fbnt_ompl/_data/models/{p}" in names for p in models)
    assert "fbnt_ompl/core/shipped.py" in names


def test_a_shipped_checkpoint_is_found_by_its_map_name(monkeypatch, tmp_path):
    from fbnt_ompl.core.errors import InputError
    from fbnt_ompl.field.checkpoint import load_field, read_checkpoint

    monkeypatch.delenv("FBNT_OMPL_DATA", raising=False)
    assert "small_house" in data.shipped_models()
    assert data.model_path("small_house") == data.data_dir("models") / "small_house.pt"
    assert read_checkpoint("small_house")["map"]["name"] == "small_house"
    assert load_field("small_house").method == "fbnt"
    # a path stays a path, and a file in the working folder wins over a shipped name
    monkeypatch.chdir(tmp_path)
    (tmp_path / "small_house").write_bytes(b"not a checkpoint")
    assert data.model_path("small_house") == Path("small_house")
    assert data.model_path("models/small_house.pt") == Path("models/small_house.pt")
    with pytest.raises(InputError, match="nor a shipped model; shipped: .*small_house"):
        read_checkpoint("no_such_map")


def test_results_name_paths_in_the_checkout_relative_to_it(tmp_path):
    assert data.portable_path(ROOT / "benchmarks" / "configs" / "x.yaml") == "benchmarks/configs/x.yaml"
    assert data.portable_path(tmp_path / "a.yaml") == str(tmp_path / "a.yaml")  # outside the checkout: absolute


def test_committed_results_name_no_machine_folder():
    """Every committed benchmark summary names its map, files and config relative to the repository root."""
    import json
    import os

    results = ROOT / "benchmarks" / "results"
    absolute = []
    for p in results.rglob("summary.json"):
        s = json.loads(p.read_text())
        named = list(s.get("files", {}).values()) + [s.get("config", {}).get("map_source") or ""]
        absolute += [f"{p}: {v}" for v in named if os.path.isabs(v)]
    for p in results.rglob("summary.md"):
        first = p.read_text().splitlines()[0] if p.read_text() else ""
        absolute += [f"{p}: {first}" for part in first.split("`")[1::2] if os.path.isabs(part)]
    assert not absolute, absolute[:5]
