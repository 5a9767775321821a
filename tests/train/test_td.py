"""The temporal-difference term: grid lookups, rollout targets, and its effect on a spurious minimum."""

import numpy as np
import pytest
import torch

from helpers import empty_world, small_config, walls_world
from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.train.losses.td import GridSampler, TDRollout, td_loss
from fbnt_ompl.train.trainer import build_model, epoch_pairs


def test_grid_sampler_matches_world_distance():
    w = walls_world()
    gs = GridSampler(w, dtype=torch.float64)
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.5, 4.5, size=(500, 2))  # also outside the map
    got = gs.distance(torch.as_tensor(q)).numpy()
    np.testing.assert_allclose(got, w.distance(q), atol=1e-9)


def test_grid_sampler_gradient_interpolates_the_central_differences():
    """The gradient is the multilinear interpolation of the grid's central differences (scipy's interpolator as
    the reference, float64), and the one-lookup distance and gradient equal the separate ones."""
    from scipy.interpolate import RegularGridInterpolator

    w = walls_world()
    gs = GridSampler(w, dtype=torch.float64)
    sd = np.array(w.signed_distance_grid, float)
    grads = np.stack(np.gradient(sd, w.resolution), -1)
    centres = [w.origin[a] + (np.arange(sd.shape[a]) + 0.5) * w.resolution for a in range(2)]
    rng = np.random.default_rng(1)
    q = rng.uniform(np.array(w.origin) + w.resolution, np.array(w.hi) - w.resolution, size=(400, 2))
    want = np.stack([RegularGridInterpolator(centres, grads[..., a])(q) for a in range(2)], -1)
    got = gs.gradient(torch.as_tensor(q)).numpy()
    np.testing.assert_allclose(got, want, atol=1e-9)
    dist, grad = gs.distance_and_gradient(torch.as_tensor(q))
    assert torch.equal(dist, gs.distance(torch.as_tensor(q))) and torch.equal(grad, gs.gradient(torch.as_tensor(q)))


def test_guard_pushes_points_out_of_the_wall_band():
    w = walls_world()
    cfg = small_config()
    ro = TDRollout(w, cfg)
    q = torch.tensor([[1.95, 1.0], [2.05, 1.5], [3.0, 3.5]])  # two at the wall, one in the open
    out = ro.guard(q, 0.03)
    clear = ro.grid.distance(out) - cfg.robot_radius
    assert bool((clear[:2] >= 0.03 - 0.02).all())
    assert torch.allclose(out[2], q[2])


def test_step_cost_is_length_over_speed_in_free_space_and_slower_at_walls():
    w = empty_world(60)
    cfg = small_config()
    ro = TDRollout(w, cfg)
    a = torch.tensor([[2.0, 2.0]])
    b = torch.tensor([[2.3, 2.4]])
    assert ro.step_cost(a, b, 1.0, 4).item() == pytest.approx(0.5, rel=1e-5)  # speed 1: time = length
    near = ro.step_cost(torch.tensor([[0.15, 2.0]]), torch.tensor([[0.15, 2.5]]), 1.0, 4)  # along the border
    assert near.item() > 2 * 0.5


def test_targets_on_a_constant_speed_field_equal_the_time_left_plus_the_step(empty_field):
    w = empty_world(40)
    ro = TDRollout(w, empty_field.cfg)
    q0 = torch.tensor([[1.0, 1.0], [1.2, 2.8]])
    g = torch.tensor([[3.0, 3.0], [2.9, 1.1]])
    target, moved = ro.targets(empty_field, q0, g, 1.0)
    t0 = empty_field.time(q0, g).detach()
    assert bool(moved.all())
    # the field is close to Euclidean, so one step of 0.3 m towards the goal keeps T consistent
    np.testing.assert_allclose(target.numpy(), t0.numpy(), rtol=0.1)


def test_td_loss_sees_a_spurious_minimum_the_eikonal_loss_does_not():
    """A hand-built T(q, g) = ||q - g| - 1| has |grad T| = 1 everywhere (the Eikonal loss is 0 at unit speed)
    but a ring of minima at distance 1 from the goal; the TD target over a 0.3 m step exposes it."""
    w = empty_world(60)
    cfg = FieldConfig(robot_radius=0.0)
    cfg.speed.d_min, cfg.speed.d_max = 0.005, 0.02
    cfg.train.td.step = 0.3

    class Ring(torch.nn.Module):
        cfg = None

        def embed(self, q):
            return q

        def time_from_embeddings(self, a, b):
            return (torch.linalg.vector_norm(a - b, dim=-1) - 1.0).abs()

        def time(self, a, b):
            return self.time_from_embeddings(a, b)

    ring = Ring()
    ro = TDRollout(w, cfg)
    g = torch.tensor([[3.0, 3.0]] * 2)
    at_ring = torch.tensor([[4.05, 3.0], [3.0, 1.95]])  # just outside the ring of spurious minima
    far = torch.tensor([[5.5, 3.0], [3.0, 0.5]])  # descending towards the ring, consistent
    assert td_loss(ring, ro, far, g, 1.0).item() < 1e-3
    assert td_loss(ring, ro, at_ring, g, 1.0).item() > 0.3  # the step crosses the ring: T rises again


def test_budget_grows_with_the_free_area():
    w = walls_world()  # about 13 m^2 free
    cfg = small_config()
    cfg.train.pairs_per_epoch = 1000
    cfg.train.pairs_per_m2 = 0.0
    assert epoch_pairs(w, cfg) == 1000
    cfg.train.pairs_per_m2 = 500.0
    assert epoch_pairs(w, cfg) == int(round(500 * w.free_area)) > 1000
    cfg.train.max_pairs_per_epoch = 2000  # the time bound caps the growth, never below pairs_per_epoch
    assert epoch_pairs(w, cfg) == 2000
    cfg.train.max_pairs_per_epoch = 10
    assert epoch_pairs(w, cfg) == 1000


def test_training_with_td_runs_and_reports_finite_loss(world):
    from fbnt_ompl.train.trainer import train

    cfg = small_config(epochs=3, td={"weight": 1.0, "pairs": 200, "horizon": 2, "start": 0.0})
    model, res = train(world, cfg, progress=False)
    steps_per_epoch = -(-epoch_pairs(world, cfg) // cfg.train.batch_size)
    assert np.isfinite(res.best_loss) and res.steps == 3 * steps_per_epoch
    assert build_model(world, cfg).n_params() == model.n_params()


def test_term_fed_by_the_steps_evaluation_equals_the_standalone_loss():
    """The TD term reuses the step's T and input gradients of the batch (T is symmetric, so one T serves the pairs
    rolled out from either end); its value and weight gradients equal the term evaluated on its own (float64)."""
    from fbnt_ompl.train.losses import StepLoss
    from fbnt_ompl.train.losses.term import Evaluation
    from fbnt_ompl.train.sampler import PairSampler

    w = walls_world()
    cfg = small_config()
    cfg.train.td.weight = 1.0
    model = build_model(w, cfg).double()
    loss = StepLoss(model, w, cfg)
    td = next(t for t in loss.terms if t.key == "td")
    b = PairSampler(w, model.dec, cfg, seed=3).batch(64, dtype=torch.float64, needs=frozenset({"grads"}))
    ev = Evaluation.of(model, b, cfg, 1.0, grads=True)
    fed = td.loss(model, ev, b, None)
    (g_fed,) = torch.autograd.grad(fed, [model.encoders.weights[0]])
    alone = td_loss(model, td.rollout, b.qs[:td.pairs], b.qg[:td.pairs], ev.blend)
    (g_alone,) = torch.autograd.grad(alone, [model.encoders.weights[0]])
    assert fed.item() > 0
    np.testing.assert_allclose(fed.item(), alone.item(), rtol=1e-9)
    np.testing.assert_allclose(g_fed.numpy(), g_alone.numpy(), rtol=1e-7, atol=1e-12)
