"""``fbnt-ompl train`` argument handling: config files and bad values give clear errors."""

from __future__ import annotations

import argparse

import pytest
import yaml

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.cli.train import add_train_arguments, config_from_args
from fbnt_ompl.field.config import FieldConfig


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
