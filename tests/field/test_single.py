"""The NTFields / P-NTFields fields: sizes, symmetry, the compiled twin against autograd, the viscous speed,
training, checkpoints that record their method, and planning through OMPL judged by the validator."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from helpers import small_config, walls_world
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.config import METHODS, FieldConfig, method_config
from fbnt_ompl.field.decomposition import Decomposition
from fbnt_ompl.field.single import SingleNetField, parameter_count, width_for
from fbnt_ompl.train.trainer import build_model, train


def _baseline(method: str, parameters: int = 3000, fourier: int = 16) -> FieldConfig:
    cfg = method_config(method, parameters=parameters)
    small = small_config(epochs=4, pairs_per_epoch=2000, batch_size=500, td={"pairs": 100}, mining={"queries": 16})
    cfg.robot_radius, cfg.decomposition, cfg.train = small.robot_radius, small.decomposition, small.train
    if method == "pntfields":
        cfg.single.fourier_features = fourier
    return cfg


def _random_field(method: str, world) -> SingleNetField:
    """An untrained field (the papers' wide initialisation: ELU/Softplus see both signs, max/min both orders)."""
    return build_model(world, _baseline(method))


@pytest.mark.parametrize("method, sizes", [("ntfields", (69_000, 270_000, 441_000)),
                                           ("pntfields", (74_000, 282_000, 453_000))])
def test_the_paper_sizes_are_met_and_counted(method, sizes):
    world = walls_world()
    for target in sizes:
        cfg = method_config(method, parameters=target)
        model = build_model(world, cfg)
        assert model.n_params() == parameter_count(cfg.single, 2, width_for(cfg.single, 2))
        assert abs(model.n_params() - target) / target < 0.03, (method, target, model.n_params())


def test_method_presets_differ_where_the_papers_do():
    nt, pnt = method_config("ntfields").single, method_config("pntfields").single
    assert (nt.fourier_features, nt.activation, nt.symmetric, nt.viscosity) == (0, "elu", "max", 0.0)
    assert (pnt.fourier_features, pnt.activation, pnt.symmetric, pnt.viscosity) == (128, "softplus", "smooth", 0.001)
    assert method_config("ntfields").train.progressive_start == 1.0  # NTFields: no progressive speed
    assert method_config("pntfields").train.progressive_start == FieldConfig().train.progressive_start
    assert set(METHODS) == {"fbnt", "ntfields", "pntfields"}
    with pytest.raises(InputError, match="--hidden"):
        method_config("fbnt", parameters=1000)
    with pytest.raises(InputError, match="method 'siren'"):
        FieldConfig(method="siren").validate(2)


@pytest.mark.parametrize("method", ["ntfields", "pntfields"])
def test_time_is_symmetric_and_at_least_the_straight_line(method):
    world = walls_world()
    model = _random_field(method, world).double()
    rng = np.random.default_rng(1)
    a = torch.tensor(rng.uniform(0.2, 3.8, (50, 2)))
    b = torch.tensor(rng.uniform(0.2, 3.8, (50, 2)))
    t_ab, t_ba = model.time(a, b), model.time(b, a)
    assert torch.allclose(t_ab, t_ba, atol=1e-12)
    assert bool((t_ab >= torch.linalg.vector_norm(a - b, dim=-1) - 1e-9).all())  # tau < 1
    assert float(model.time(a, a).detach().abs().max()) < 1e-5


@pytest.mark.parametrize("method", ["ntfields", "pntfields"])
def test_compiled_twin_matches_autograd(method):
    world = walls_world()
    model = _random_field(method, world)
    rng = np.random.default_rng(2)
    qs, qg = rng.uniform(-0.5, 4.5, (64, 2)), rng.uniform(-0.5, 4.5, (64, 2))
    t, gs, gg = model.fast.both_grads(qs, qg)
    ref = model.double()
    a = torch.tensor(qs, requires_grad=True)
    b = torch.tensor(qg, requires_grad=True)
    tt = ref.time(a, b)
    ga, gb = torch.autograd.grad(tt.sum(), [a, b])
    np.testing.assert_allclose(t, tt.detach().numpy(), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(gs, ga.numpy(), rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(gg, gb.numpy(), rtol=1e-8, atol=1e-9)


def test_viscous_speed_uses_the_laplacian_of_tau():
    """P-NTFields' training speed 1 / (1/S + gamma L^2 Laplacian(tau)) against a finite-difference Laplacian."""
    world = walls_world()
    model = _random_field("pntfields", world).double()
    gamma = model.cfg.single.viscosity
    rng = np.random.default_rng(3)
    qs, qg = torch.tensor(rng.uniform(0.5, 3.5, (8, 2))), torch.tensor(rng.uniform(0.5, 3.5, (8, 2)))
    _, s_visc, _ = model.time_and_speed(qs, qg, create_graph=True)
    _, s_plain, _ = model.time_and_speed(qs, qg, create_graph=False)

    def tau(a):
        p = model.embed(torch.cat([a, qg]))
        return model.net.tau(p[: len(a), 2:], p[len(a):, 2:])

    h = 1e-3
    lap = sum((tau(qs + h * e) - 2 * tau(qs) + tau(qs - h * e)) / h ** 2
              for e in (torch.tensor([1.0, 0.0], dtype=qs.dtype), torch.tensor([0.0, 1.0], dtype=qs.dtype)))
    expected = 1.0 / torch.clamp(1.0 / s_plain + gamma * model.length ** 2 * lap, min=1e-3)
    torch.testing.assert_close(s_visc.detach(), expected.detach(), rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("method", ["ntfields", "pntfields"])
def test_training_lowers_the_loss_and_the_checkpoint_records_the_method(method, tmp_path):
    from fbnt_ompl.field.checkpoint import load_field, read_checkpoint, save_field

    from fbnt_ompl.train.sampler import PairSampler
    from fbnt_ompl.train.losses import pair_loss

    world = walls_world()
    cfg = _baseline(method)
    cfg.train.epochs = 12
    before = build_model(world, cfg)
    held_out = PairSampler(world, before.dec, cfg, seed=99).batch(2000)
    model, res = train(world, cfg, progress=False)
    assert res.epochs == 12 and np.isfinite(res.best_loss)
    # held-out loss after / before: seeds 0-3 gave 0.52-0.87 (NTFields) and 0.83-0.94 (P-NTFields), 1 or 2 threads
    assert float(pair_loss(model, held_out, cfg).detach()) < 0.97 * float(pair_loss(before, held_out, cfg).detach())
    path = tmp_path / f"{method}.pt"
    save_field(path, model, world)
    assert read_checkpoint(path)["method"] == method
    back = load_field(path, world, method=method)
    assert isinstance(back, SingleNetField) and back.method == method
    q = np.array([[0.5, 0.5], [3.5, 3.5]])
    np.testing.assert_allclose(back.time_and_grad(q, q[::-1])[0], model.time_and_grad(q, q[::-1])[0])
    with pytest.raises(InputError, match=f"a {method} field; the fbnt planner needs one trained with"):
        load_field(path, world, method="fbnt")


def test_time_budget_ends_training_after_the_budget():
    world = walls_world()
    cfg = _baseline("ntfields")
    cfg.train.epochs = 10_000  # ignored: the budget decides
    cfg.train.time_budget_s = 2.0
    _, res = train(world, cfg, progress=False)
    assert res.epochs >= 1 and 2.0 <= res.cpu_s < 12.0, res.cpu_s


def test_the_decomposition_is_the_same_as_fbnt_uses():
    """The pair sampler draws over ``model.dec``: the same region for every method."""
    world = walls_world()
    fb = build_model(world, small_config())
    nt = build_model(world, _baseline("ntfields"))
    assert isinstance(fb.dec, Decomposition) and np.array_equal(fb.dec.kept, nt.dec.kept)
