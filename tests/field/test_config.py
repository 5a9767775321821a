import pytest

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.train.options import parse_subdomains
from fbnt_ompl.field.config import DecompositionConfig, FieldConfig, SpeedConfig, TrainConfig


@pytest.mark.parametrize("mutate, word", [
    (lambda c: setattr(c, "robot_radius", -0.1), "robot radius"),
    (lambda c: setattr(c.decomposition, "subdomains", (0, 3)), "subdomains"),
    (lambda c: setattr(c.decomposition, "subdomains", (3, 3, 3)), "subdomains"),
    (lambda c: setattr(c.decomposition, "overlap", 1.0), "overlap"),
    (lambda c: setattr(c.decomposition, "overlap", 0.0), "overlap"),
    (lambda c: setattr(c.decomposition, "target_width", -2.0), "target_width"),
    (lambda c: setattr(c.decomposition, "window", "box"), "window"),
    (lambda c: setattr(c.speed, "d_min", 0.0), "d_min"),
    (lambda c: setattr(c.speed, "d_max", 0.01), "d_max"),
    (lambda c: setattr(c.model, "hidden", (16, 0)), "hidden"),
    (lambda c: setattr(c.model, "embedding", 0), "embedding"),
    (lambda c: setattr(c.train, "lr", 0.0), "lr"),
    (lambda c: setattr(c.train, "near_fraction", 1.5), "near_fraction"),
    (lambda c: setattr(c.train.eikonal, "form", "l2"), "eikonal.form"),
    (lambda c: setattr(c.train, "rollback", 0.5), "rollback"),
    (lambda c: setattr(c.train.mining, "fraction", 1.0), "mining.fraction"),
    (lambda c: setattr(c.train.mining, "every", 0), "mining.every"),
    (lambda c: setattr(c.train.td, "horizon", 0), "td.horizon"),
    (lambda c: setattr(c.train.path_bound, "weight", 1.0) or setattr(c.train.mining, "fraction", 0.0),
     "needs mining"),
])
def test_bad_values_give_one_line_errors(mutate, word):
    cfg = FieldConfig()
    mutate(cfg)
    with pytest.raises(InputError) as exc:
        cfg.validate(2)
    msg = str(exc.value)
    assert word in msg and "\n" not in msg


def test_defaults_validate_and_round_trip():
    cfg = FieldConfig().validate(2)
    back = FieldConfig.from_dict(cfg.to_dict())
    assert back == cfg


def test_from_dict_rejects_unknown_settings():
    d = FieldConfig().to_dict()
    d["model"]["depth"] = 3
    with pytest.raises(InputError, match="depth"):
        FieldConfig.from_dict(d)


def test_parse_subdomains():
    assert parse_subdomains("8x5") == (8, 5)
    assert parse_subdomains("4") == (4,)
    for bad in ("0x3", "axb", "", "3x"):
        with pytest.raises(InputError):
            parse_subdomains(bad)


def test_section_validators_return_self():
    assert isinstance(DecompositionConfig().validate(), DecompositionConfig)
    assert isinstance(SpeedConfig().validate(), SpeedConfig)
    assert isinstance(TrainConfig().validate(), TrainConfig)


def test_train_arguments_build_a_config():
    import argparse

    from fbnt_ompl.cli.train import add_train_arguments, config_from_args

    ap = argparse.ArgumentParser()
    add_train_arguments(ap)
    args = ap.parse_args(["small_house", "-o", "m.pt", "--robot-radius", "0.25", "--subdomains", "6x4",
                          "--epochs", "7", "--seed", "3"])
    cfg = config_from_args(args, 2)
    assert cfg.robot_radius == 0.25 and cfg.decomposition.subdomains == (6, 4)
    assert cfg.train.epochs == 7 and cfg.train.seed == 3 and cfg.model.seed == 3
    args = ap.parse_args(["m", "-o", "x.pt", "--subdomains", "5"])
    assert config_from_args(args, 2).decomposition.subdomains == (5, 5)
    with pytest.raises(SystemExit) as exc:  # the parser refuses it ...
        ap.parse_args(["m", "-o", "x.pt", "--robot-radius", "-1"])
    assert exc.value.code == 2
    args.robot_radius = -1.0  # ... and so does the config, for callers that skip the parser
    with pytest.raises(InputError, match="robot radius"):
        config_from_args(args, 2)


def test_the_paper_config_switches_off_every_training_addition():
    """``configs/paper.yaml`` trains eq. 8 alone: each addition the defaults make to the paper's training is off."""
    from pathlib import Path

    from fbnt_ompl.train.options import read_field_config

    paper = read_field_config(str(Path(__file__).resolve().parents[2] / "configs" / "paper.yaml")).train
    default = TrainConfig()
    assert (paper.eikonal.form, default.eikonal.form) == ("paper", "inverse")
    for name, off in (("lower_bound.weight", 0.0), ("progressive_start", 1.0), ("mining.fraction", 0.0),
                      ("td.weight", 0.0), ("pairs_per_m2", 0.0), ("wall_normal.weight", 0.0)):
        get = lambda c: getattr(getattr(c, name.split(".")[0]), name.split(".")[1]) if "." in name else getattr(c, name)  # noqa: E731
        assert get(paper) == off and get(default) != off, name


def test_the_quick_config_changes_only_the_epochs_and_the_learning_rates():
    """``configs/quick.yaml`` is the defaults with a fifth of the epochs at a higher learning rate, nothing else."""
    from dataclasses import asdict
    from pathlib import Path

    from fbnt_ompl.train.options import read_field_config

    quick = read_field_config(str(Path(__file__).resolve().parents[2] / "configs" / "quick.yaml"))
    default = FieldConfig()
    assert quick.train.epochs * 5 == default.train.epochs
    assert quick.train.lr > default.train.lr and quick.train.lr_final > default.train.lr_final
    got, want = asdict(quick), asdict(default)
    for key in ("epochs", "lr", "lr_final"):
        del got["train"][key], want["train"][key]
    assert got == want
