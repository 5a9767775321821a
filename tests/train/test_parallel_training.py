"""Data-parallel training (fbnt_ompl.train.parallel): one worker is the single-worker training bit for bit, two
workers train a field as good as one, and a worker that dies or a Ctrl-C never leaves a partial checkpoint.

The Ray tests share one local Ray of two CPUs (a module fixture), as ``fbnt-ompl train --workers`` would start."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import torch

from fbnt_ompl.core.errors import WorkerFailed
from fbnt_ompl.field.checkpoint import read_checkpoint
from fbnt_ompl.pipeline import train_and_save
from fbnt_ompl.train.losses import pair_loss
from fbnt_ompl.train.parallel import train_parallel
from fbnt_ompl.train.sampler import PairSampler
from fbnt_ompl.train.trainer import Shard, build_model, train

from helpers import small_config, small_field_config, walls_world


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_shares_add_up_and_streams_differ():
    for n in (1, 7, 4000, 4001):
        assert sum(Shard(k, 3).share(n) for k in range(3)) == n
    assert Shard(0, 4).seed(5) == 5  # worker 0 draws what a single worker draws
    seeds = {Shard(k, 4).seed(5) for k in range(4)} | {Shard(k, 4).seed(6) for k in range(4)}
    assert len(seeds) == 8 and all(0 <= s < 2 ** 63 for s in seeds)


def test_a_group_of_one_is_the_single_worker_training(tmp_path):
    """The data-parallel loop itself (DistributedDataParallel, shares, all-reduced epoch loss) on one worker,
    with mining and the path bound on: the same weights and losses as ``train``."""
    import torch.distributed as dist

    w = walls_world()
    cfg = small_config(epochs=3, mining={"fraction": 0.2, "start": 0.3, "every": 1}, path_bound={"weight": 1.0})
    single_model, single = train(w, cfg, progress=False)
    dist.init_process_group("gloo", init_method=f"file://{tmp_path / 'group'}", rank=0, world_size=1)
    try:
        group_model, group = train(w, cfg, progress=False, shard=Shard(0, 1))
    finally:
        dist.destroy_process_group()
    assert single.history == group.history and single.steps == group.steps
    assert _same(single_model.state_dict(), group_model.state_dict())


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_two_workers_train_as_well_as_one(local_ray):
    w = walls_world()
    cfg = small_field_config()
    held = PairSampler(w, build_model(w, cfg).dec, cfg, seed=99).batch(4000)
    one, r1 = train_parallel(w, cfg, 1, progress=False)
    two, r2 = train_parallel(w, cfg, 2, progress=False)  # raises if the workers' final weights differ
    assert r2.workers == 2 and r2.steps == r1.steps and r2.epochs == r1.epochs
    ratio = float(pair_loss(two, held, cfg).detach()) / float(pair_loss(one, held, cfg).detach())
    # held-out loss of 2 workers / 1 worker: 0.991-1.009 over seeds 0-3 (seed-to-seed spread of 1 worker: 9 %)
    assert abs(ratio - 1) < 0.05
    assert not _same(one.state_dict(), two.state_dict())  # the second worker's pairs did count


def test_a_time_budget_ends_every_worker_at_the_same_step(local_ray):
    w = walls_world()
    cfg = small_config(time_budget_s=2.0)
    model, res = train_parallel(w, cfg, 2, progress=False)
    assert res.steps > 0 and res.epochs >= 1 and np.isfinite(res.best_loss)


def test_a_killed_worker_is_reported_and_nothing_is_written(local_ray, tmp_path):
    out = tmp_path / "field.pt"
    out.write_bytes(b"the old checkpoint")
    w = walls_world()
    cfg = small_config(epochs=400)
    kill = lambda actors: threading.Timer(3.0, local_ray.kill, (actors[0],)).start()  # noqa: E731
    with pytest.raises(WorkerFailed, match="worker 1 of 2 died") as err:
        train_and_save(w, cfg, out, report_queries=0, progress=False, workers=2, on_start=kill)
    assert "\n" not in str(err.value) and "nothing was written" in str(err.value)
    assert out.read_bytes() == b"the old checkpoint"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["field.pt"]


def test_ctrl_c_keeps_the_old_checkpoint(local_ray, tmp_path, monkeypatch):
    import fbnt_ompl.train.trainer as trainer

    out = tmp_path / "field.pt"
    out.write_bytes(b"the old checkpoint")
    w = walls_world()
    cfg = small_config(epochs=400)
    real = trainer._keep_best

    def ctrl_c_after_epoch_2(model, opt, cfg, res, epoch, *args):  # Ctrl-C in worker 0 (this process) mid-training
        best = real(model, opt, cfg, res, epoch, *args)
        if epoch == 2:
            raise KeyboardInterrupt
        return best

    monkeypatch.setattr(trainer, "_keep_best", ctrl_c_after_epoch_2)
    with pytest.raises(KeyboardInterrupt):
        train_and_save(w, cfg, out, report_queries=0, progress=False, workers=2)
    assert out.read_bytes() == b"the old checkpoint"
    kept = tmp_path / "field.interrupted.pt"  # the best state so far, beside the finished one (single-worker rule)
    assert kept.is_file() and read_checkpoint(kept)["extra"]["interrupted"]
