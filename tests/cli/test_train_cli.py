"""``fbnt-ompl train`` argument handling: config files and bad values give clear errors."""

from __future__ import annotations

import argparse

import pytest
import yaml

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.cli.train import add_train_arguments, config_from_args
from fbnt_ompl.field.config import FieldConfig

pytestmark = pytest.mark.usefixtures("seed_and_threads")  # torch seed 0, one thread: as in tests/field


def _args(*argv):
    p = argparse.ArgumentParser()
    add_train_arguments(p)
    return p.parse_args(["small_house", "-o", "m.pt", *argv])


def test_config_file_and_flags(tmp_path):
    cfg = FieldConfig()
    cfg.train.epochs = 7
    path = tmp_path / "field.yaml"
    path.write_text(yaml.safe_dump(cfg.to_dict()))
    got = config_from_args(_args("--config", str(path), "--hidden", "10,10"), 2)
    assert got.train.epochs == 7 and got.model.hidden == (10, 10)


@pytest.mark.parametrize("content, msg", [("train: [1, 2", "malformed YAML"), ("- 1\n- 2\n", "expected a mapping"),
                                          ("model: {depth: 3}\n", "unknown settings")])
def test_bad_config_files(tmp_path, content, msg):
    path = tmp_path / "bad.yaml"
    path.write_text(content)
    with pytest.raises(InputError, match=msg):
        config_from_args(_args("--config", str(path)), 2)


def test_bad_flags(tmp_path):
    with pytest.raises(InputError, match="not found"):
        config_from_args(_args("--config", str(tmp_path / "missing.yaml")), 2)
    with pytest.raises(InputError, match="--hidden"):
        config_from_args(_args("--hidden", "wide"), 2)


def _tiny_map_and_config(tmp_path):
    import numpy as np

    from fbnt_ompl.core.maps.ros import save_ros_map
    from fbnt_ompl.core.world import GridWorld
    from helpers import tiny_config

    occ = np.zeros((40, 30), bool)
    occ[18:22, :20] = True
    save_ros_map(GridWorld(occ, 0.1, np.zeros(2), name="tiny"), tmp_path / "tiny.yaml")
    cfg = tiny_config(0.1, epochs=2, pairs_per_epoch=1000, pairs_per_m2=0.0, batch_size=500, mining={"queries": 20})
    (tmp_path / "field.yaml").write_text(yaml.safe_dump(cfg.to_dict()))
    return str(tmp_path / "tiny.yaml"), str(tmp_path / "field.yaml")


def test_one_worker_writes_the_checkpoint_of_a_plain_train(tmp_path):
    import torch

    from fbnt_ompl.cli.commands import main
    from fbnt_ompl.field.checkpoint import read_checkpoint

    world, field = _tiny_map_and_config(tmp_path)
    common = ["--config", field, "--robot-radius", "0.1", "--report-queries", "0", "--no-progress"]
    assert main(["train", world, "-o", str(tmp_path / "plain.pt"), *common]) == 0
    assert main(["train", world, "-o", str(tmp_path / "one.pt"), "--workers", "1", *common]) == 0
    a, b = read_checkpoint(tmp_path / "plain.pt"), read_checkpoint(tmp_path / "one.pt")
    assert a["config"] == b["config"] and a["extra"].keys() == b["extra"].keys()  # no 'workers' entry for one
    assert all(torch.equal(a["state_dict"][k], b["state_dict"][k]) for k in a["state_dict"])


@pytest.mark.parametrize("flags, message", [
    (["--address", "127.0.0.1:1"], "--address: a training runs on a Ray cluster only with --workers N"),
    (["--workers", "0"], "workers"),
    (["--workers", "2", "--device", "cuda"], "--workers 2: data-parallel training runs on CPUs"),
    (["--workers", "2", "--address", "127.0.0.1:1"], "--address 127.0.0.1:1: no Ray cluster answers there"),
])
def test_bad_worker_flags_are_one_line_errors(tmp_path, capsys, flags, message):
    from fbnt_ompl.cli.commands import main

    world, field = _tiny_map_and_config(tmp_path)
    try:
        code = main(["train", world, "-o", str(tmp_path / "m.pt"), "--config", field, *flags])
    except SystemExit as exc:  # argparse's own check of a flag's value
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and not (tmp_path / "m.pt").exists()
