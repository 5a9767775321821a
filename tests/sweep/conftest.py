"""Tiny sweeps: two 4 x 3 m ROS maps, a field config that trains in seconds, and a spec writer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from fbnt_ompl.core.maps.ros import save_ros_map
from fbnt_ompl.core.world import GridWorld

TINY_FIELD = {"decomposition": {"subdomains": [2, 2], "bounds": "map"},
              "model": {"fourier_features": 8, "hidden": [16, 16], "embedding": 8},
              "train": {"epochs": 3, "pairs_per_epoch": 2000, "pairs_per_m2": 0.0, "batch_size": 1000,
                        "local_extent": 1.5, "td": {"pairs": 200}, "mining": {"queries": 20}}}


@pytest.fixture(scope="session")
def sweep_maps(tmp_path_factory) -> Path:
    """A folder with ``tinya.yaml`` and ``tinyb.yaml`` (walls in different places) and ``field.yaml``."""
    d = tmp_path_factory.mktemp("sweep_maps")
    for name, (a, b, c, e) in (("tinya", (18, 22, 0, 20)), ("tinyb", (10, 14, 10, 30))):
        occ = np.zeros((40, 30), bool)
        occ[a:b, c:e] = True
        save_ros_map(GridWorld(occ, 0.1, np.zeros(2), name=name), d / f"{name}.yaml")
    (d / "field.yaml").write_text(yaml.safe_dump(TINY_FIELD))
    return d


def _tiny_spec(folder: Path, name: str = "spec.yaml", epochs: int = 3, seeds=(0, 1), bench: bool = True,
              **bench_options) -> Path:
    """A two-map sweep in ``folder``: tiny trainings (maps x ``seeds``) and, with ``bench``, a benchmark of
    fbnt, rrtconnect, lazyprm and fmm on 6 queries per map in shards of 2, with the seed-0 fields."""
    maps = folder.parent / "maps"
    field = dict(TINY_FIELD, train={**TINY_FIELD["train"], "epochs": epochs})
    (folder / "field.yaml").write_text(yaml.safe_dump(field))
    spec = {"name": "tiny", "out": "out",
            "train": {"maps": [str(maps / "tinya.yaml"), str(maps / "tinyb.yaml")], "seeds": list(seeds),
                      "robot_radius": 0.1, "report_queries": 4, "configs": {"tiny": {"config": "field.yaml"}}}}
    if bench:
        spec["bench"] = {"maps": spec["train"]["maps"], "planners": "fbnt,rrtconnect,lazyprm,fmm", "queries": 6,
                         "shard_size": 2, "robot_radius": 0.1, "time_limit": 2.0, "models": ["tiny"],
                         **bench_options}
    path = folder / name
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


@pytest.fixture
def sweep_dir(tmp_path, sweep_maps) -> Path:
    """A fresh folder beside a copy of the tiny maps (``../maps``), for a spec and its outputs."""
    import shutil

    shutil.copytree(sweep_maps, tmp_path / "maps")
    d = tmp_path / "sweep"
    d.mkdir()
    return d


@pytest.fixture(scope="session")
def tiny_spec():
    """:func:`_tiny_spec`: ``tiny_spec(folder, ...)`` writes a two-map sweep spec and returns its path."""
    return _tiny_spec
