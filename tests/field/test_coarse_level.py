"""The coarse level under the subdomains (``DecompositionConfig.coarse_width``): built, checked, summed into the
embedding by the training path and by the compiled twin alike, stored in checkpoints, trained."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from helpers import small_config

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.checkpoint import load_field, save_field
from fbnt_ompl.field.decomposition import Decomposition
from fbnt_ompl.field.kernels.fbnt import FastField
from fbnt_ompl.train.trainer import build_model, train


def _two_level_config(**train_kw):
    cfg = small_config(**train_kw)
    cfg.decomposition.subdomains = (4, 4)
    cfg.decomposition.coarse_width = 2.5
    return cfg


def _randomise_last_layers(model, seed=0):
    """The last layers start at a tenth of the SIREN scale and the coarse level's biases at 0: give them values."""
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for _, enc in model.levels():
            for p in (enc.weights[-1], enc.biases[-1]):
                p.copy_(torch.randn(p.shape, generator=gen, dtype=p.dtype))


def test_coarse_level_is_built_checked_and_stored(world):
    cfg = _two_level_config().validate(world.dim)
    dec = Decomposition.build(world, cfg.decomposition)
    assert dec.counts.tolist() == [4, 4] and dec.coarse.counts.tolist() == [2, 2]
    assert dec.coarse.coarse is None and np.allclose(dec.coarse.lo, dec.lo) and np.allclose(dec.coarse.hi, dec.hi)
    free = world.cell_centres()[~world.occupied]
    assert dec.coarse.covers(free).all()
    back = Decomposition.from_dict(dec.to_dict())
    assert back.to_dict() == dec.to_dict() and back.coarse.n_sub == dec.coarse.n_sub
    one = Decomposition.build(world, small_config().validate(world.dim).decomposition)
    assert one.coarse is None and "coarse" not in one.to_dict()


def test_bad_coarse_width_is_a_one_line_error(world):
    cfg = small_config()
    cfg.decomposition.coarse_width = -1.0
    with pytest.raises(InputError, match="coarse_width -1.0"):
        cfg.validate(world.dim)
    cfg = _two_level_config()
    cfg.decomposition.coarse_width = 0.5  # finer than the 1 m cells of the 4 x 4 grid
    with pytest.raises(InputError, match="expected fewer than the 4x4"):
        Decomposition.build(world, cfg.validate(world.dim).decomposition)


def test_embedding_is_the_sum_of_the_levels(world):
    two = build_model(world, _two_level_config()).double()
    one = build_model(world, _one_level_like(world)).double()
    # the subdomains' encoders are seeded as a one-level field's; the coarse level has a stream of its own
    for a, b in zip(two.encoders.state_dict().values(), one.encoders.state_dict().values()):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert not torch.equal(two.coarse.freqs[0], two.encoders.freqs[0])
    assert two.n_params() == one.n_params() + two.coarse.n_params()
    _randomise_last_layers(two)
    q = torch.tensor(np.random.default_rng(0).uniform(0.0, 4.0, size=(300, 2)))
    coarse_part = two.embed(q) - _fine_only(two, q)
    assert coarse_part.abs().max() > 0.1  # the coarse level contributes
    torch.testing.assert_close(two.embed(q), two.embed_dense(q), rtol=0, atol=1e-12)


def _one_level_like(world):
    cfg = small_config()
    cfg.decomposition.subdomains = (4, 4)
    return cfg


def _fine_only(model, q):
    point, sub, wn = model._pairs(model.dec, q)
    phi = model.encoders.forward_grouped(model._normalise(model.dec, q[point], sub), sub)
    return q.new_zeros(len(q), model.cfg.model.embedding).index_add(0, point, wn[:, None] * phi)


def test_compiled_twin_matches_autograd(world):
    """The compiled twin's time gradients of a two-level field are autograd's (its embedding is checked against the
    numpy reference in test_fast.py)."""
    model = build_model(world, _two_level_config()).double()
    _randomise_last_layers(model, seed=1)
    rng = np.random.default_rng(2)
    x, y = rng.uniform(world.lo, world.hi, size=(200, 2)), rng.uniform(world.lo, world.hi, size=(200, 2))
    t, gs, gg = FastField(model).both_grads(x, y)
    qs, qg = torch.tensor(x, requires_grad=True), torch.tensor(y, requires_grad=True)
    tt = model.time(qs, qg)
    ags, agg = torch.autograd.grad(tt.sum(), [qs, qg])
    np.testing.assert_allclose(t, tt.detach().numpy(), atol=1e-10)
    np.testing.assert_allclose(gs, ags.numpy(), atol=1e-9)
    np.testing.assert_allclose(gg, agg.numpy(), atol=1e-9)


def test_two_level_checkpoint_round_trip_and_training(world, tmp_path):
    model, res = train(world, _two_level_config(epochs=2, mining={"fraction": 0.0}), progress=False)
    fresh = build_model(world, _two_level_config())
    moved = [not torch.equal(a, b) for a, b in zip(model.coarse.parameters(), fresh.coarse.parameters())]
    assert res.steps > 0 and all(moved)  # the coarse level is trained
    path = tmp_path / "two.pt"
    save_field(path, model, world)
    back = load_field(path, world, robot_radius=model.cfg.robot_radius)
    assert back.dec.coarse is not None and back.cfg.decomposition.coarse_width == 2.5
    x = np.random.default_rng(3).uniform(0.3, 3.7, size=(50, 2))
    y = np.random.default_rng(4).uniform(0.3, 3.7, size=(50, 2))
    np.testing.assert_allclose(back.both_grads(x, y)[0], model.both_grads(x, y)[0], atol=1e-9)
