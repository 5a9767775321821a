"""What training must do on any machine: lower the held-out loss, learn the Euclidean time at constant speed,
give the same weights for the same seed. No test here depends on one machine's floating-point results."""

import numpy as np
import pytest
import torch

from fbnt_ompl.train.sampler import PairSampler, wall_normals
from fbnt_ompl.train.losses import pair_loss
from fbnt_ompl.train.trainer import build_model, train

from helpers import RECIPES, small_config


@pytest.fixture(scope="module")
def trained_empty_field():
    """The constant-speed field trained now by the recipe of the ``empty_field`` fixture (about 10 s)."""
    make_world, make_config = RECIPES["empty_field"]
    torch.manual_seed(0)
    return train(make_world(), make_config(), progress=False)[0]


@pytest.mark.parametrize("form", ["inverse", "paper"])
def test_a_few_dozen_steps_lower_the_loss(world, form):
    cfg = small_config(epochs=1, pairs_per_epoch=20000, batch_size=500, warmup_steps=5, eikonal={"form": form})
    model = build_model(world, cfg)
    held = PairSampler(world, model.dec, cfg, seed=99).batch(2000)
    before = float(pair_loss(model, held, cfg).detach())
    model, res = train(world, cfg, progress=False, model=model)
    after = float(pair_loss(model, held, cfg).detach())
    assert res.steps == 40
    assert after < 0.7 * before  # seeds 0-3, 1 or 2 threads: 0.51-0.55 (inverse), 0.39-0.45 (log)


def test_sampler_mixes_near_obstacle_and_local_pairs(world):
    cfg = small_config(near_fraction=0.5, inside_fraction=0.1, local_fraction=0.5, local_extent=0.5)
    model = build_model(world, cfg)
    s = PairSampler(world, model.dec, cfg, seed=0)
    qs, qg = s.pairs(4000)
    d = world.distance(qs)
    assert 0.07 < np.mean(d < 0) < 0.13
    near = (d - cfg.robot_radius <= cfg.speed.d_max + 0.2) & (d >= 0)
    assert np.mean(near) >= 0.5
    dist = np.linalg.norm(qs - qg, axis=1)
    assert np.mean(dist <= 0.5 + 1e-9) >= 0.5
    assert model.dec.covers(qs).all() and model.dec.covers(qg).all()
    # seeded
    qs2, _ = PairSampler(world, model.dec, cfg, seed=0).pairs(4000)
    np.testing.assert_array_equal(qs, qs2)


def test_the_same_seed_gives_the_same_weights(world):
    cfg = small_config(epochs=2, pairs_per_epoch=1000, batch_size=500)
    a = [train(world, cfg, progress=False)[0] for _ in range(2)]
    sa, sb = a[0].state_dict(), a[1].state_dict()
    assert sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)
    cfg.train.seed = 1
    other = train(world, cfg, progress=False)[0].state_dict()
    assert not all(torch.equal(sa[k], other[k]) for k in sa)


def test_the_expected_time_is_printed_first_and_changes_no_weight(world, capsys):
    """With the progress bar, training first prints how long it will take (timed passes on a stream of pairs of
    its own); the weights are those of a training without the estimate."""
    cfg = small_config(epochs=2)
    quiet, _ = train(world, cfg, progress=False)
    shown, _ = train(world, cfg, progress=True)
    err = capsys.readouterr().err
    assert "train: 2 epochs of" in err and "on this machine" in err
    for k, v in quiet.state_dict().items():
        assert torch.equal(v, shown.state_dict()[k]), k


def test_constant_speed_gives_euclidean_time(trained_empty_field):
    empty_field = trained_empty_field
    rng = np.random.default_rng(3)
    a, b = rng.uniform(0.3, 3.7, size=(300, 2)), rng.uniform(0.3, 3.7, size=(300, 2))
    t, g = empty_field.time_and_grad(a, b)
    euclid = np.linalg.norm(a - b, axis=1)
    rel = np.abs(t - euclid) / euclid
    assert np.median(rel) < 0.12, np.median(rel)  # seeds 0-3: 0.014-0.017
    assert np.median(np.abs(np.linalg.norm(g, axis=1) - 1)) < 0.1


def test_sight_line_times_are_the_free_segments_travel_times():
    from fbnt_ompl.field.speed import motion_time
    from fbnt_ompl.train.sampler import sight_line_times
    from helpers import walls_world

    w = walls_world()  # wall across x = 2 m below y = 2.8 m
    cfg = small_config()
    qs = np.array([[1.5, 1.5], [1.5, 1.5], [2.5, 3.5], [1.5, 2.0]])
    qg = np.array([[1.5, 2.5], [2.5, 1.5], [3.5, 3.5], [1.5, 2.0]])  # free, through the wall, free, zero length
    c = sight_line_times(w, 0.1, cfg, qs, qg)
    assert np.isinf(c[1]) and np.isfinite(c[[0, 2, 3]]).all() and c[3] == 0.0
    step = 0.025
    for i in (0, 2):
        assert c[i] == pytest.approx(motion_time(w, 0.1, cfg.speed, qs[i], qg[i], step), rel=1e-3)
        assert c[i] >= np.linalg.norm(qg[i] - qs[i])  # S* <= 1 m/s


def test_upper_bound_penalises_only_a_time_above_the_sight_line(world):
    torch.manual_seed(0)
    cfg = small_config(upper_bound={"weight": 1.0})
    model = build_model(world, cfg)
    sampler = PairSampler(world, model.dec, cfg, seed=3)
    b = sampler.batch(400, dtype=torch.float32)
    assert b.sight is not None and torch.isfinite(b.sight).any() and torch.isinf(b.sight).any()
    off = small_config(upper_bound={"weight": 0.0})
    with_ub = pair_loss(model, b, cfg).item()
    without = pair_loss(model, b, off).item()
    t = model.time_and_speed(b.qs, b.qg)[0].detach()
    seen = torch.isfinite(b.sight)
    over = (torch.relu(t[seen] - b.sight[seen]) / (b.sight[seen] + 0.1)) ** 2
    assert with_ub - without == pytest.approx(over.sum().item() / len(b), rel=1e-3, abs=1e-7)
    assert PairSampler(world, model.dec, off, seed=3).batch(10).sight is None  # off: nothing computed


def test_seam_spread_is_zero_inside_one_subdomain_and_enters_the_loss(world):
    torch.manual_seed(0)
    cfg = small_config(seam={"weight": 0.5})
    model = build_model(world, cfg)
    sampler = PairSampler(world, model.dec, cfg, seed=4)
    b = sampler.batch(300, dtype=torch.float32)
    pts = torch.cat([b.qs, b.qg])
    spread = model.seam_spread(pts).detach()  # [2N]
    idx, w = model.dec.candidates_torch(pts)
    single = (w > 0).sum(1) == 1  # points one subdomain covers alone
    assert single.any() and (~single).any()
    assert torch.all(spread[single] == 0) and torch.all(spread[~single] >= 0) and spread[~single].max() > 0
    m = cfg.model
    extra = 0.5 * (m.alpha * m.beta) ** 2 * (spread[:len(b)] + spread[len(b):]).mean().item()
    assert pair_loss(model, b, cfg).item() - pair_loss(model, b, small_config()).item() == pytest.approx(extra, rel=1e-3)


def test_wall_normals_point_away_from_the_nearest_obstacle(world):
    # the wall of the test world fills 1.9 <= x <= 2.1 below y = 2.8; the map's edge counts as an obstacle
    n = wall_normals(world, np.array([[1.7, 1.0], [2.3, 1.0], [3.0, 0.3]]))
    np.testing.assert_allclose(n, [[-1, 0], [1, 0], [0, 1]], atol=1e-6)


def test_wall_normal_term_turns_the_descent_away_from_walls(world):
    """Trained with the term, -grad T at points of the slow band points away from the nearest wall far more often
    than without it (the same seed and steps); measured margin of the mean cosine 0.49. The one-sided term
    (``wall_normal.inward``) turns it less (it only penalises heading into the wall): measured margin 0.12 (seeds 0-2:
    0.10-0.14)."""
    rng = np.random.default_rng(5)
    free = world.cell_centres()[~world.occupied]
    d = world.distance(free)
    band = free[(d > 0.15) & (d < 0.35)]  # clearance of the robot (0.1 m) below d_max: S* < 1
    q, g = band[rng.choice(len(band), 300)], free[rng.choice(len(free), 300)]
    n = wall_normals(world, q)
    cos = {}
    for weight, inward in ((0.0, False), (1.0, False), (1.0, True)):
        cfg = small_config(epochs=15, wall_normal={"weight": weight, "inward": inward}, mining={"fraction": 0.0})
        model, _ = train(world, cfg, progress=False)
        _, grad = model.time_and_grad(q, g)
        cos[weight, inward] = float(((-grad * n).sum(1) / np.linalg.norm(grad, axis=1)).mean())
    assert cos[1.0, False] > cos[0.0, False] + 0.2
    assert cos[0.0, False] + 0.05 < cos[1.0, True] < cos[1.0, False]
    cfg = small_config(wall_normal={"weight": 1.0})
    b = PairSampler(world, build_model(world, cfg).dec, cfg, seed=3).batch(10)
    off = small_config(wall_normal={"weight": 0.0})
    assert b.ns.shape == (10, 2) and PairSampler(world, model.dec, off, seed=3).batch(10).ns is None


def test_the_held_out_loss_is_recorded_without_changing_the_training(world):
    cfg = small_config(epochs=3, pairs_per_epoch=1000, batch_size=500)
    plain, res_plain = train(world, cfg, progress=False)
    cfg.train.early_stop.pairs = 500
    recorded, res = train(world, cfg, progress=False)
    assert res_plain.held_out == [] and len(res.held_out) == 3 and np.all(np.isfinite(res.held_out))
    sa, sb = plain.state_dict(), recorded.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)  # the held-out pairs are a stream of their own
    assert not res.stopped_early


def test_the_early_stop_ends_training_when_the_held_out_loss_stalls(world):
    # progress would need the held-out loss to fall to a thousandth of its best in an epoch: after the first epoch
    # none counts as progress
    cfg = small_config(epochs=6, pairs_per_epoch=1000, batch_size=500,
                       early_stop={"pairs": 500, "patience": 2, "min_delta": 0.999, "start": 0.0})
    _, res = train(world, cfg, progress=False)
    assert res.stopped_early and res.epochs == 3 and len(res.held_out) == 3
    cfg.train.early_stop.start = 1.0  # no stop before the end
    _, res = train(world, cfg, progress=False)
    assert not res.stopped_early and res.epochs == 6


@pytest.mark.parametrize("bad", [{"pairs": -1}, {"patience": 2}, {"pairs": 10, "min_delta": 1.0},
                                 {"pairs": 10, "start": 1.5}])
def test_early_stop_settings_are_checked(bad):
    from fbnt_ompl.core.errors import InputError

    with pytest.raises(InputError, match="early_stop"):
        small_config(early_stop=bad).validate(2)
