import numpy as np
import torch

from fbnt_ompl.field.data import PairSampler
from fbnt_ompl.field.mining import DescentMiner
from fbnt_ompl.field.trainer import build_model, train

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
