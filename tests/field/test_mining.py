import numpy as np
import torch

from fbnt_ompl.train.sampler import PairSampler
from fbnt_ompl.train.mining import DescentMiner
from fbnt_ompl.train.trainer import build_model, train

from fieldtest_helpers import small_config, walls_world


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
    cfg = small_config(epochs=4, mine_fraction=0.3, mine_every=2, mine_queries=16, mine_from=0.25)
    _, res = train(world, cfg, progress=False)
    assert res.mined_s > 0 and np.isfinite(res.best_loss)
    cfg.train.mine_fraction = 0.0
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
