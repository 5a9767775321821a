"""Planning without torch: a checkpoint's numpy copy (cached by content), the frozen field it builds, the same
values as the torch module's, the same errors, and a plan process that never imports torch."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import torch
from helpers import fixture_path, load_fixture, small_config

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.io import file_digest
from fbnt_ompl.field import checkpoint
from fbnt_ompl.field.checkpoint import load_field, load_inference_field, read_checkpoint, read_checkpoint_np, save_field
from fbnt_ompl.field.frozen import FrozenField
from fbnt_ompl.train.trainer import build_model


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv(checkpoint.CACHE_ENV, str(folder))
    return folder


def _same(a, b):
    """``a`` (torch.load's dict) and ``b`` (its numpy copy) hold the same values, tensors as arrays."""
    if isinstance(a, torch.Tensor):
        assert isinstance(b, np.ndarray) and b.dtype == a.numpy().dtype
        np.testing.assert_array_equal(a.numpy(), b)
    elif isinstance(a, dict):
        assert sorted(a) == sorted(b)
        for k in a:
            _same(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _same(x, y)
    else:
        assert a == b and type(a) is type(b)


def test_numpy_copy_equals_the_checkpoint_and_is_cached_by_content(cache, tmp_path):
    src = fixture_path("rooms_default")
    path = tmp_path / "m.pt"
    path.write_bytes(src.read_bytes())
    raw = read_checkpoint(path)
    first = read_checkpoint_np(path)  # read with torch, copy written
    assert len(list(cache.glob("*.npz"))) == 1
    second = read_checkpoint_np(path)  # from the copy
    _same(raw, first)
    _same(raw, second)
    other = tmp_path / "other.pt"  # another file: its own copy
    other.write_bytes(fixture_path("open_room_fbnt").read_bytes())
    read_checkpoint_np(other)
    assert len(list(cache.glob("*.npz"))) == 2


def test_a_damaged_copy_is_read_again_and_an_empty_setting_turns_the_cache_off(cache, tmp_path, monkeypatch):
    path = fixture_path("rooms_default")
    read_checkpoint_np(path)
    (copy,) = cache.glob("*.npz")
    copy.write_bytes(b"not an npz")
    _same(read_checkpoint(path), read_checkpoint_np(path))
    assert copy.stat().st_size > 1000  # written again
    off = tmp_path / "off"
    monkeypatch.setenv(checkpoint.CACHE_ENV, "")
    _same(read_checkpoint(path), read_checkpoint_np(path))
    assert checkpoint.cache_dir() is None and not off.exists()


def test_save_writes_the_copy(cache, world, tmp_path):
    model = build_model(world, small_config())
    save_field(tmp_path / "f.pt", model, world)
    assert [p.name for p in cache.glob("*.npz")] == [file_digest(tmp_path / "f.pt") + ".npz"]


@pytest.mark.parametrize("name", ["rooms_default", "open_room_fbnt"])
def test_frozen_field_gives_the_torch_fields_values(cache, name):
    world, model = load_fixture(name)
    frozen = load_inference_field(fixture_path(name), world, robot_radius=model.cfg.robot_radius)
    assert isinstance(frozen, FrozenField) and frozen.cfg == model.cfg and frozen.n_params() == model.n_params()
    assert frozen.meta["map"] == model.meta["map"]
    rng = np.random.default_rng(0)
    lo, hi = world.lo, world.hi
    qs, qg = rng.uniform(lo, hi, (200, world.dim)), rng.uniform(lo, hi, (200, world.dim))
    for a, b in zip(model.both_grads(qs, qg), frozen.both_grads(qs, qg)):
        np.testing.assert_array_equal(a, b)
    ea, _ = model.embed_np(qs)
    eb, _ = frozen.embed_np(qs)
    np.testing.assert_array_equal(ea, eb)
    np.testing.assert_array_equal(model.time_from_embeddings_np(ea, ea[::-1]),
                                  frozen.time_from_embeddings_np(eb, eb[::-1]))
    t_torch = model.time(torch.as_tensor(qs, dtype=torch.float32), torch.as_tensor(qg, dtype=torch.float32))
    np.testing.assert_allclose(frozen.both_grads(qs, qg)[0], t_torch.detach().numpy(), rtol=1e-4, atol=1e-4)


def test_two_levels_freeze_alike(cache, world, tmp_path):
    cfg = small_config()
    cfg.decomposition.subdomains = (4, 4)
    cfg.decomposition.coarse_width = 2.5
    model = build_model(world, cfg.validate(world.dim))
    gen = torch.Generator().manual_seed(0)
    with torch.no_grad():  # the last layers start small and the coarse biases at 0: give them values
        for _, enc in model.levels():
            for p in (enc.weights[-1], enc.biases[-1]):
                p.copy_(torch.randn(p.shape, generator=gen))
    save_field(tmp_path / "two.pt", model, world)
    frozen = load_inference_field(tmp_path / "two.pt", world)
    assert frozen.coarse is not None and len(frozen.levels()) == 2
    q = np.random.default_rng(1).uniform(world.lo, world.hi, (100, 2))
    for a, b in zip(model.both_grads(q, q[::-1]), frozen.both_grads(q, q[::-1])):
        np.testing.assert_array_equal(a, b)


def test_the_same_errors_as_load_field(cache, tmp_path):
    world, model = load_fixture("rooms_default")
    path = fixture_path("rooms_default")
    for kwargs, match in [({"robot_radius": 0.5}, "robot radius"), ({"method": "ntfields"}, "ntfields planner")]:
        for load in (load_field, load_inference_field):
            with pytest.raises(InputError, match=match):
                load(path, world, **kwargs)
    with pytest.raises(InputError, match="not found"):
        load_inference_field(tmp_path / "missing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a model at all")
    with pytest.raises(InputError, match="junk.pt"):
        load_inference_field(junk)
    single = load_inference_field(fixture_path("open_room_ntfields"), method="ntfields")
    assert single.method == "ntfields" and not isinstance(single, FrozenField)  # the torch module


def test_a_planner_from_a_checkpoint_runs_without_torch(cache):
    """A new process plans with a cached checkpoint and never imports torch."""
    read_checkpoint_np("small_house")  # the copy, as `train` or a first plan leaves it
    code = """
import sys
import numpy as np
from fbnt_ompl.core.maps.registry import load_map
from fbnt_ompl.ompl.session import PlanSession
s = PlanSession(load_map("small_house"), 0.2, "fbnt", model="small_house")
print("torch" in sys.modules, type(s.model).__name__)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=os.environ, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split()[-2:] == ["False", "FrozenField"]


def test_a_frozen_field_pickles_without_its_twin(cache):
    import pickle

    world, model = load_fixture("rooms_default")
    frozen = load_inference_field(fixture_path("rooms_default"), world)
    q = np.random.default_rng(2).uniform(world.lo, world.hi, (20, 2))
    t0 = frozen.both_grads(q, q[::-1])[0]  # builds the twin
    back = pickle.loads(pickle.dumps(frozen))
    assert back._fast is None
    np.testing.assert_array_equal(back.both_grads(q, q[::-1])[0], t0)


def test_what_json_cannot_hold_skips_the_copy_not_the_read(cache, world, tmp_path):
    """A checkpoint whose extras JSON cannot hold (an int key, a numpy integer) is read as it is, without a copy."""
    model = build_model(world, small_config())
    save_field(tmp_path / "odd.pt", model, world, extra={"counts": {3: 1}})
    assert not list(cache.glob("*.npz"))
    data = read_checkpoint_np(tmp_path / "odd.pt")
    assert data["extra"]["counts"] == {3: 1} and isinstance(data["state_dict"]["encoders.freqs"], np.ndarray)
    assert not list(cache.glob("*.npz"))
