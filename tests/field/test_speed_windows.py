import numpy as np
import pytest
import torch

from fbnt_ompl.field.config import SpeedConfig
from fbnt_ompl.field.speed import free_speed, speed_floor, target_speed
from fbnt_ompl.field.windows import window_np, window_torch


def test_target_speed_numpy_and_torch_agree_and_saturate():
    cfg = SpeedConfig(d_min=0.02, d_max=0.3, s_const=1.0)
    d = np.linspace(-0.5, 1.0, 301)
    s_np = target_speed(d, 0.2, cfg)
    s_t = target_speed(torch.tensor(d), 0.2, cfg)
    assert isinstance(s_t, torch.Tensor)
    np.testing.assert_allclose(s_np, s_t.numpy(), rtol=1e-12)
    assert np.all(np.diff(s_np) >= -1e-12)  # monotone in clearance
    assert s_np[d - 0.2 >= 0.3].min() == pytest.approx(1.0) == free_speed(cfg)
    assert s_np[d - 0.2 <= 0.02].max() == pytest.approx(speed_floor(cfg))
    assert 0 < speed_floor(cfg) < 0.05


@pytest.mark.parametrize("kind", ["gaussian", "cosine"])
def test_window_vanishes_outside_box_and_gradient_matches_fd(kind):
    rng = np.random.default_rng(0)
    c, h = np.array([1.0, 2.0]), np.array([0.5, 0.8])
    x = c + rng.uniform(-2, 2, size=(400, 2)) * h
    w, g = window_np(x, np.broadcast_to(c, x.shape), np.broadcast_to(h, x.shape), kind, 0.5, 2.0)
    inside = np.all(np.abs(x - c) < h, axis=1)
    assert np.all(w[~inside] == 0) and np.all(w[inside] > 0)
    wt = window_torch(torch.tensor(x), torch.tensor(c), torch.tensor(h), kind, 0.5, 2.0).numpy()
    np.testing.assert_allclose(w, wt, atol=1e-12)
    eps = 1e-6
    for j in range(2):
        e = np.zeros(2)
        e[j] = eps
        wp, _ = window_np(x + e, np.broadcast_to(c, x.shape), np.broadcast_to(h, x.shape), kind, 0.5, 2.0)
        wm, _ = window_np(x - e, np.broadcast_to(c, x.shape), np.broadcast_to(h, x.shape), kind, 0.5, 2.0)
        np.testing.assert_allclose(g[:, j], (wp - wm) / (2 * eps), atol=1e-5)
    # C^1 edge with power 2: the window and its slope are tiny just inside the edge
    edge = c + np.array([[0.999 * h[0], 0.0]])
    we, ge = window_np(edge, c[None], h[None], kind, 0.5, 2.0)
    assert we[0] < 1e-4 and np.abs(ge).max() < 0.05
