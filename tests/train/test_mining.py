import numpy as np
import torch

from fbnt_ompl.train.sampler import PairSampler
from fbnt_ompl.train.mining import DescentMiner
from fbnt_ompl.train.trainer import build_model, train

from helpers import small_config, walls_world


def test_miner_pool_concentrates_where_descents_stall(empty_field):
    # the obstacle-free field drives ends into the walls of walls_world, where the guard holds them
    world = walls_world()
    miner = DescentMiner(world, 0.1, queries=64, max_steps=300, seed=3)
    n = miner.mine(empty_field)
    assert n == len(miner.pool_s) == len(miner.pool_g) > 64
    assert miner.stalled > 0
    clear = world.distance(miner.pool_s) - 0.1
    assert clear.min() >= 0.0  # guarded descents never enter obstacles
    uniform = PairSampler(world, empty_field.dec, empty_field.cfg, seed=0).points_free(4000)
    near = lambda c: float(np.mean(c < 0.1))  # noqa: E731
    assert near(clear) > 2 * near(world.distance(uniform) - 0.1)  # stalls pile up along walls
    s, g = miner.draw(50)
    assert s.shape == g.shape == (50, 2)


def test_batch_takes_extra_pairs_and_drops_uncovered_ones():
    world = walls_world()
    cfg = small_config()
    model = build_model(world, cfg)
    sampler = PairSampler(world, model.dec, cfg, seed=0)
    es = np.array([[3.0, 3.5], [3.2, 3.5], [-5.0, 1.0]])  # the last is outside the map
    eg = np.array([[3.5, 3.5], [3.5, 3.2], [1.0, 1.0]])
    b = sampler.batch(100, extra=(es, eg), dtype=torch.float64)
    assert len(b) == 100
    got = b.qs.numpy()
    for row in es[:2]:
        assert np.isclose(got, row).all(axis=1).any()
    assert not np.isclose(got, es[2]).all(axis=1).any()


def test_training_with_mining_records_its_time():
    world = walls_world()
    cfg = small_config(epochs=4, mining={"fraction": 0.3, "every": 2, "queries": 16, "start": 0.25})
    _, res = train(world, cfg, progress=False)
    assert res.mined_s > 0 and np.isfinite(res.best_loss)
    cfg.train.mining.fraction = 0.0
    _, res0 = train(world, cfg, progress=False)
    assert res0.mined_s == 0.0


def test_three_dimensional_training_mines_and_descends_with_the_guard():
    from fbnt_ompl.descent.descent import ClearanceGuard, extract_paths
    from fbnt_ompl.core.world import GridWorld

    occ = np.zeros((12, 12, 12), bool)
    occ[5:7, :8, :] = True  # a wall across x with an opening at large y
    world = GridWorld(occupied=occ, resolution=0.2, origin=np.zeros(3), name="box3d")
    cfg = small_config(epochs=3, mine_fraction=0.3, mine_every=1, mine_queries=8, mine_from=0.3)
    cfg.decomposition.subdomains = (2, 2, 2)
    model, res = train(world, cfg, progress=False)
    assert res.mined_s > 0 and np.isfinite(res.best_loss)
    guard = ClearanceGuard.from_world(world, 0.1, 0.03)
    s, g = np.array([[0.5, 0.5, 1.2]]), np.array([[1.9, 0.5, 1.2]])
    out = extract_paths(model, s, g, max_steps=100, guard=guard, keep_traces=True, fallback=True)
    for ends in out.traces[0]:
        assert ends.shape[1] == 3
        assert world.distance(ends).min() >= 0.1 + 0.03 - 0.02


def test_path_bounds_are_travel_times_along_refined_descents(empty_field):
    """With a speed model the miner keeps pairs along its refined, converged descents and the time between them
    along the path: never below the straight-line time (S* <= 1), never below the segment's own travel time
    where the segment is the path, and the loss term is zero where T is below them."""
    from fbnt_ompl.field.speed import motion_time
    from fbnt_ompl.train.losses import StepLoss

    world = walls_world()
    miner = DescentMiner(world, 0.1, queries=64, max_steps=300, seed=3, bounds=empty_field.cfg.speed)
    miner.mine(empty_field)
    converged = 64 - miner.stalled
    assert converged > 0 and len(miner.bound_paths) == converged
    a, b, c = miner.draw_bounds(400)
    assert a.shape == b.shape == (400, 2) and c.shape == (400,)
    assert np.all(c >= np.linalg.norm(b - a, axis=1) - 1e-9)
    # consecutive points of one path: the bound is that segment's travel time
    start, count = miner.bound_paths[np.argmax(miner.bound_paths[:, 1])]
    p, t = miner.bound_points[start:start + count], miner.bound_times[start:start + count]
    seg = motion_time(world, 0.1, empty_field.cfg.speed, p[0], p[1], miner.refiner.step)
    assert abs((t[1] - t[0]) - seg) < 1e-6 * max(seg, 1.0)
    cfg = small_config(path_bound={"weight": 1.0}, td={"weight": 0.0})
    step_loss = StepLoss(empty_field, world, cfg)
    assert "path_bounds" in step_loss.needs
    pairs = PairSampler(world, empty_field.dec, cfg, seed=0).batch(64, dtype=torch.float32)
    ta, tb = torch.as_tensor(a, dtype=torch.float32), torch.as_tensor(b, dtype=torch.float32)
    big = torch.full((400,), 1e6)
    with_slack = step_loss(pairs, 1.0, (ta, tb, big))
    without = step_loss(pairs, 1.0, None)
    assert float(with_slack.detach()) == float(without.detach())  # T far below every bound: no penalty
    tight = step_loss(pairs, 1.0, (ta, tb, torch.zeros(400)))
    assert float(tight.detach()) > float(without.detach())


def test_training_with_path_bounds_runs_and_needs_mining():
    import pytest

    from fbnt_ompl.core.errors import InputError

    world = walls_world()
    cfg = small_config(epochs=3, mining={"fraction": 0.3, "every": 1, "queries": 16, "start": 0.3},
                       path_bound={"weight": 1.0, "pairs": 64})
    _, res = train(world, cfg, progress=False)
    assert np.isfinite(res.best_loss) and res.mined_s > 0
    with pytest.raises((InputError, ValueError)):
        small_config(path_bound={"weight": 1.0}, mining={"fraction": 0.0}).validate()


def test_stalled_mining_queries_get_planner_paths_for_the_bounds(empty_field):
    """With ``chains`` the queries the descent did not solve are planned with the aids (a field of the empty map
    on the walled map stalls at the wall): their clear paths join the bounds."""
    from fbnt_ompl.descent.subgoals import path_clear

    world = walls_world()
    plain = DescentMiner(world, 0.1, queries=64, max_steps=300, seed=3, bounds=empty_field.cfg.speed)
    plain.mine(empty_field)
    miner = DescentMiner(world, 0.1, queries=64, max_steps=300, seed=3, bounds=empty_field.cfg.speed, chains=64)
    miner.mine(empty_field)
    assert miner.stalled == plain.stalled > 0 and miner.chained > 0
    assert len(miner.bound_paths) == len(plain.bound_paths) + miner.chained
    for start, count in miner.bound_paths[len(plain.bound_paths):]:
        assert path_clear(world, 0.1, miner.bound_points[start:start + count])


def test_lower_path_bound_lifts_a_time_below_the_fraction_of_the_path(empty_field):
    from fbnt_ompl.train.losses import StepLoss

    world = walls_world()
    cfg = small_config(path_bound={"weight": 1.0}, td={"weight": 0.0})
    low = small_config(path_bound={"weight": 1.0, "lower": 0.9}, td={"weight": 0.0})
    pairs = PairSampler(world, empty_field.dec, cfg, seed=0).batch(64, dtype=torch.float32)
    a = torch.tensor([[0.5, 3.5], [3.5, 3.5]])
    b = torch.tensor([[0.5, 3.0], [3.5, 1.0]])
    t = empty_field.time(a, b).detach()  # [2]
    for c, penalised in ((t / 0.95, False), (t / 0.8, True)):  # T at 0.95 and at 0.8 of the path's time
        plain = float(StepLoss(empty_field, world, cfg)(pairs, 1.0, (a, b, c)).detach())
        lifted = float(StepLoss(empty_field, world, low)(pairs, 1.0, (a, b, c)).detach())
        assert (lifted > plain) == penalised
