import math

import numpy as np
import pytest
import torch

from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.field.decomposition import Decomposition
from fbnt_ompl.field.fbnt import TimeField
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.world import GridWorld

from helpers import small_config


def _model(world, cfg=None, double=True):
    cfg = (cfg or small_config()).validate(world.dim)
    m = TimeField(Decomposition.build(world, cfg.decomposition), cfg)
    return m.double() if double else m


def _points(n, lo=0.15, hi=3.85, d=2, seed=0):
    return torch.tensor(np.random.default_rng(seed).uniform(lo, hi, size=(n, d)))


def test_symmetry_and_zero_on_diagonal(world):
    m = _model(world)
    a, b = _points(200, seed=1), _points(200, seed=2)
    t_ab, t_ba = m.time(a, b), m.time(b, a)
    torch.testing.assert_close(t_ab, t_ba, rtol=0, atol=1e-12)
    assert m.time(a, a).abs().max() < 1e-12
    assert (t_ab > 0).all()


def test_active_embedding_equals_dense(world):
    m = _model(world)
    q = _points(300, lo=0.0, hi=4.0)
    torch.testing.assert_close(m.embed(q), m.embed_dense(q), rtol=0, atol=1e-12)


def test_autograd_speed_matches_finite_differences(world):
    m = _model(world)
    a, b = _points(50, seed=3), _points(50, seed=4)
    _, ss, sg = m.time_and_speed(a, b, create_graph=False)
    eps = 1e-6
    grad = torch.zeros_like(a)
    for j in range(2):
        e = torch.zeros(2, dtype=a.dtype)
        e[j] = eps
        grad[:, j] = (m.time(a + e, b) - m.time(a - e, b)) / (2 * eps)
    torch.testing.assert_close(ss.detach(), 1 / grad.norm(dim=1), rtol=1e-5, atol=1e-8)
    grad_g = torch.zeros_like(b)
    for j in range(2):
        e = torch.zeros(2, dtype=a.dtype)
        e[j] = eps
        grad_g[:, j] = (m.time(a, b + e) - m.time(a, b - e)) / (2 * eps)
    torch.testing.assert_close(sg.detach(), 1 / grad_g.norm(dim=1), rtol=1e-5, atol=1e-8)


def test_fast_time_and_grad_matches_autograd(world):
    m = _model(world)
    with torch.no_grad():  # make the embedding non-trivial
        for w in m.encoders.weights:
            w.mul_(3.0)
    a, b = _points(400, lo=-0.1, hi=4.1, seed=5), _points(400, seed=6)
    qa = a.clone().requires_grad_(True)
    t = m.time(qa, b)
    (g,) = torch.autograd.grad(t.sum(), qa)
    t_fast, g_fast = m.time_and_grad(a.numpy(), b.numpy())
    np.testing.assert_allclose(t_fast, t.detach().numpy(), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(g_fast, g.numpy(), rtol=1e-8, atol=1e-9)
    t2, gs, gg = m.both_grads(a.numpy(), b.numpy())
    _, g_other = m.time_and_grad(b.numpy(), a.numpy())
    np.testing.assert_allclose(gs, g_fast, atol=1e-12)
    np.testing.assert_allclose(gg, g_other, atol=1e-12)


def test_float32_model_fast_path_close_to_autograd(world):
    m = _model(world, double=False)
    a, b = _points(100, seed=7).float(), _points(100, seed=8).float()
    qa = a.clone().requires_grad_(True)
    (g,) = torch.autograd.grad(m.time(qa, b).sum(), qa)
    _, g_fast = m.time_and_grad(a.numpy(), b.numpy())
    np.testing.assert_allclose(g_fast, g.numpy(), rtol=1e-3, atol=1e-4)


def test_three_dimensional_field_runs():
    w = GridWorld(occupied=np.zeros((10, 10, 10), bool), resolution=0.1, origin=np.zeros(3))
    cfg = FieldConfig(robot_radius=0.05)
    cfg.decomposition.subdomains = (2, 2, 2)
    cfg.model.hidden = (8,)
    m = _model(w, cfg)
    a, b = _points(20, 0.05, 0.95, 3, 1), _points(20, 0.05, 0.95, 3, 2)
    qa = a.clone().requires_grad_(True)
    (g,) = torch.autograd.grad(m.time(qa, b).sum(), qa)
    _, g_fast = m.time_and_grad(a.numpy(), b.numpy())
    np.testing.assert_allclose(g_fast, g.numpy(), rtol=1e-8, atol=1e-10)


def test_parameter_count(world):
    m = _model(world)
    cfg = m.cfg.model
    widths = [2 * cfg.fourier_features, *cfg.hidden, cfg.embedding]
    per = sum(a * b + b for a, b in zip(widths[:-1], widths[1:]))
    assert m.n_params() == per * m.dec.n_sub


def test_grouped_time_generator_sums_smooth_maxima_of_groups(world):
    """``ModelConfig.groups``: T is alpha / G times the sum over groups of coordinates of eq. 6's smooth maximum;
    the compiled twin and its gradients agree with autograd; one group is eq. 6."""
    import numpy_reference as ref

    cfg = small_config()
    cfg.model.groups = 4  # 8 coordinates: 4 groups of 2
    m = _model(world, cfg)
    with torch.no_grad():
        m.encoders.weights[-1].mul_(10.0)  # embeddings far enough apart that the groups' maxima differ
    a, b = _points(100, seed=5), _points(100, seed=6)
    with torch.no_grad():
        ea, eb = m.embed(a), m.embed(b)
    z = 3.0 * (ea - eb).abs().reshape(100, 4, 2)
    want = 3.0 / 4 * (torch.logsumexp(z, -1) - math.log(2)).sum(-1)
    torch.testing.assert_close(m.time(a, b), want, rtol=0, atol=1e-12)
    one = float(m.time_from_embeddings(ea[:1], eb[:1])[0])
    m.cfg.model.groups = 1
    assert float(m.time_from_embeddings(ea[:1], eb[:1])[0]) != pytest.approx(one)  # the grouping changes T
    m.cfg.model.groups = 4
    m._fast_cache = None
    x, y = a.numpy(), b.numpy()
    for got, exp in zip(m.both_grads(x, y), ref.both_grads(m, x, y)):
        np.testing.assert_allclose(got, exp, atol=1e-10)
    np.testing.assert_allclose(m.time_from_embeddings_np(ea.detach().numpy(), eb.detach().numpy()),
                               want.detach().numpy(), atol=1e-12)
    t, ss, _, gs, _ = m.time_and_speed(a, b, create_graph=False, with_grads=True)
    np.testing.assert_allclose(m.both_grads(x, y)[1], gs.numpy(), atol=1e-9)
    with pytest.raises(InputError, match="groups 3: expected a divisor of embedding 8"):
        small_config().model.__class__(embedding=8, groups=3).validate()
