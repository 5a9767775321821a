import pickle

import numpy as np
import pytest
import torch

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.checkpoint import load_field, save_field
from fbnt_ompl.train.trainer import build_model

from helpers import empty_world, small_config


@pytest.fixture
def saved(tmp_path, world):
    model = build_model(world, small_config())
    path = tmp_path / "field.pt"
    save_field(path, model, world, extra={"note": "test"})
    return model, path


def test_round_trip_gives_identical_field(saved, world):
    model, path = saved
    back = load_field(path, world, robot_radius=model.cfg.robot_radius)
    assert back.cfg == model.cfg
    assert back.dec.kept.tolist() == model.dec.kept.tolist()
    q = np.random.default_rng(0).uniform(0.2, 3.8, size=(50, 2))
    g = q[::-1].copy()
    t1, g1 = model.time_and_grad(q, g)
    t2, g2 = back.time_and_grad(q, g)
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(g1, g2)
    assert back.meta["extra"]["note"] == "test"
    assert back.meta["map"]["fingerprint"] == world.fingerprint()


def test_a_setting_the_checkpoint_predates_reads_as_it_was_trained(saved, world):
    """A checkpoint written before the wall-normal term existed was trained without it, whatever today's default
    is; one that stores the setting keeps its value."""
    model, path = saved
    data = torch.load(path, weights_only=True)
    assert data["config"]["train"]["wall_normal"]["weight"] == model.cfg.train.wall_normal.weight
    del data["config"]["train"]["wall_normal"]
    torch.save(data, path)
    assert load_field(path, world).cfg.train.wall_normal.weight == 0.0
    data["config"]["train"]["wall_normal"] = {"weight": 0.25}
    torch.save(data, path)
    assert load_field(path, world).cfg.train.wall_normal.weight == 0.25


def test_a_checkpoint_with_flat_training_settings_loads_them_into_the_terms(saved, world):
    """Checkpoints written before the loss terms were declared store flat names (``td_weight``, ``mine_every``) and
    settings removed since at the value that behaves as today's code: they load to the config they were trained
    with; a removed setting at another value is refused in one line."""
    model, path = saved
    data = torch.load(path, weights_only=True)
    flat = {k: v for k, v in data["config"]["train"].items() if not isinstance(v, dict)}
    flat.update(loss="inverse", paper_weight=0.1, lower_bound_weight=1.0, td_weight=0.5, td_pairs=321,
                td_from=0.2, td_directions=0, time_weight=0.0, weight_decay=0.0, mine_every=7,
                wall_normal_weight=0.0, path_bound_lower=0.0)
    data["config"]["train"] = flat
    data["config"]["speed"]["margin"] = 0.0
    torch.save(data, path)
    cfg = load_field(path, world).cfg.train
    assert (cfg.td.weight, cfg.td.pairs, cfg.td.start, cfg.mining.every, cfg.wall_normal.weight) == (0.5, 321, 0.2, 7, 0.0)
    data["config"]["train"]["time_weight"] = 0.5
    torch.save(data, path)
    with pytest.raises(InputError, match="time_weight 0.5 was removed"):
        load_field(path, world)


def test_other_map_is_an_error_unless_forced(saved):
    _, path = saved
    other = empty_world(40)
    with pytest.raises(InputError, match="trained on map"):
        load_field(path, other)
    assert load_field(path, other, force=True) is not None


def test_other_robot_radius_is_an_error(saved, world):
    _, path = saved
    with pytest.raises(InputError, match="robot radius"):
        load_field(path, world, robot_radius=0.3)


def test_truncated_and_foreign_files_are_input_errors(saved, tmp_path):
    _, path = saved
    data = path.read_bytes()
    cut = tmp_path / "cut.pt"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="cut.pt"):
        load_field(cut)
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a model at all")
    with pytest.raises(InputError):
        load_field(junk)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(InputError, match="not a fbnt_ompl checkpoint"):
        load_field(foreign)
    with pytest.raises(InputError, match="not found"):
        load_field(tmp_path / "missing.pt")


def test_save_is_atomic(saved, world, tmp_path):
    model, path = saved
    before = path.read_bytes()
    with pytest.raises((AttributeError, TypeError, pickle.PicklingError)):  # fails while writing
        save_field(path, model, world, extra={"unpicklable": lambda: 0})
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
