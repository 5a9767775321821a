"""Data-parallel training of one field on Ray workers: ``fbnt-ompl train MAP --workers N [--address ADDR]``.

This process is worker 0 and ``N - 1`` Ray actors are the others, one CPU each, reserved together in a placement
group. All ``N`` join one ``torch.distributed`` process group (gloo backend; its TCP store is served by this process
at its node's address, and this process watches the actors until all have joined) and run the ordinary training loop (:func:`~fbnt_ompl.train.trainer.train`) with their
:class:`~fbnt_ompl.train.trainer.Shard`: each draws its share of every epoch's pairs from its own seeded streams,
``DistributedDataParallel`` averages the gradients in the backward pass, and the epoch losses are averaged, so the
workers hold the same weights throughout. Worker 0 returns the trained field; its caller
(:func:`~fbnt_ompl.pipeline.train_and_save`) builds the subgoal graph and the report and writes the checkpoint
atomically, as after a single-worker training. The actors return only their timings, so a cluster needs no shared
file system.

A worker that dies (killed, out of memory, node lost) or fails ends the training with :class:`WorkerFailed`
naming it; Ctrl-C in this process stops every worker and keeps worker 0's best state under the single-worker rule
(never over a finished checkpoint). Every worker must end with worker 0's weights (checked, by a digest).
"""

from __future__ import annotations

import datetime
import hashlib
import logging
import os
import time
from typing import Callable, Optional

from fbnt_ompl.core.errors import InputError, WorkerFailed
from fbnt_ompl.core.world import GridWorld
from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.train.cluster import error_cause, start_ray

log = logging.getLogger(__name__)

GROUP_TIMEOUT_S = 600.0
"""Seconds a worker waits for the others at a collective (the rendezvous, a step's gradients, an epoch's loss)
before it gives up. Every worker mines its descents at the same step, so the longest wait is one mining round."""

START_TIMEOUT_S = 120.0
"""Seconds to wait for the cluster to reserve the workers' CPUs."""


def _run_worker(world: GridWorld, cfg_dict: dict, rank: int, size: int, host: str, port: int, timeout_s: float
                ) -> dict:
    """Worker ``rank``'s part of the training (in a Ray actor): join the group, train the shard, leave."""
    import torch.distributed as dist

    from fbnt_ompl.train.trainer import Shard, train

    cfg = FieldConfig.from_dict(cfg_dict)
    timeout = datetime.timedelta(seconds=timeout_s)
    store = dist.TCPStore(host, port, size, is_master=False, timeout=timeout)
    store.set(f"ready{rank}", "1")  # worker 0 waits for these while it watches the actors
    dist.init_process_group("gloo", store=store, rank=rank, world_size=size, timeout=timeout)
    try:
        model, res = train(world, cfg, progress=False, shard=Shard(rank, size))
    finally:
        dist.destroy_process_group()
    import ray

    return {"rank": rank, "cpu_s": res.cpu_s, "seconds": res.seconds, "steps": res.steps,
            "node": ray.get_runtime_context().get_node_id(), "weights": weights_digest(model)}


def weights_digest(model) -> str:
    """SHA-256 of a model's weights and buffers (the workers of a training must end with the same)."""
    h = hashlib.sha256()
    for name, t in sorted(model.state_dict().items()):
        h.update(name.encode())
        h.update(t.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


class _Worker:
    """A Ray actor that runs one worker of the training (:func:`_run_worker`)."""

    def run(self, *args) -> dict:
        return _run_worker(*args)


def train_parallel(world: GridWorld, cfg: FieldConfig, workers: int, address: Optional[str] = None,
                   progress: bool = True, on_start: Optional[Callable[[list], None]] = None,
                   timeout_s: float = GROUP_TIMEOUT_S):
    """Train ``cfg`` on ``world`` with ``workers`` data-parallel workers; returns ``(field, TrainResult)`` as
    :func:`~fbnt_ompl.train.trainer.train` does (``cpu_s`` is the sum over the workers).

    Args:
        world: the map.
        cfg: the validated field config (a time budget counts worker 0's CPU seconds: each worker trains as long).
        workers: workers in all, this process included (>= 1; 1 is :func:`~fbnt_ompl.train.trainer.train` itself).
        address: a Ray cluster's address (default ``RAY_ADDRESS``, else a local Ray with ``workers - 1`` CPUs); in
            a process already connected to Ray (a sweep's task) that connection is used.
        progress: a progress bar (worker 0's steps).
        on_start: called with the actor handles of workers 1 to ``N - 1`` once they run (tests kill one there).
        timeout_s: how long a worker waits for the others at a collective.

    Raises:
        InputError: bad settings, or a cluster that cannot give ``workers - 1`` CPUs.
        WorkerFailed: a worker died or failed; the others are stopped.
    """
    from fbnt_ompl.train.trainer import Shard, train

    workers = int(workers)
    if workers < 1:
        raise InputError(f"--workers {workers}: expected at least 1")
    if workers == 1:
        return train(world, cfg, progress=progress)
    import torch.distributed as dist

    try:
        import ray
    except ImportError:
        raise InputError("--workers: data-parallel training runs on Ray, which is not installed: "
                         "pip install 'fbnt_ompl[ray]'") from None
    owned = not ray.is_initialized()
    if owned:
        start_ray(address, workers - 1, what="--workers")
        cores = os.cpu_count() or 1
        if not (address or os.environ.get("RAY_ADDRESS")) and workers > cores:
            log.warning("%d workers on a local Ray of this machine's %d cores: they share the cores", workers, cores)
    from ray.util.placement_group import placement_group, remove_placement_group
    from ray.util.scheduling_strategies import PlacementGroupSchedulingStrategy

    pg, actors = None, []
    t0 = time.perf_counter()
    try:
        pg = placement_group([{"CPU": 1}] * (workers - 1))
        try:
            ray.get(pg.ready(), timeout=START_TIMEOUT_S)
        except ray.exceptions.GetTimeoutError:
            free = ray.available_resources().get("CPU", 0)
            raise InputError(f"--workers {workers}: the Ray cluster did not give {workers - 1} CPUs for the other "
                             f"workers within {START_TIMEOUT_S:.0f} s ({free:g} free; this process is worker 0)"
                             ) from None
        host = ray.util.get_node_ip_address()
        timeout = datetime.timedelta(seconds=timeout_s)
        store = dist.TCPStore(host, 0, workers, is_master=True, timeout=timeout, wait_for_workers=False)
        remote = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(_Worker)
        actors = [remote.options(scheduling_strategy=PlacementGroupSchedulingStrategy(
            pg, placement_group_bundle_index=k)).remote() for k in range(workers - 1)]
        world_ref, cfg_dict = ray.put(world), cfg.to_dict()
        refs = [a.run.remote(world_ref, cfg_dict, k + 1, workers, host, store.port, timeout_s)
                for k, a in enumerate(actors)]
        if on_start is not None:
            on_start(actors)
        log.info("training on %d workers (rendezvous at %s:%d)", workers, host, store.port)
        _wait_for_workers(ray, store, refs, workers)
        try:
            dist.init_process_group("gloo", store=store, rank=0, world_size=workers, timeout=timeout)
            try:
                model, res = train(world, cfg, progress=progress, shard=Shard(0, workers))
            finally:
                dist.destroy_process_group()
        except (RuntimeError, ConnectionError) as exc:  # a collective failed: find the worker that went
            raise WorkerFailed(_which_failed(ray, refs, workers, exc)) from None
        if res.interrupted:
            return model, res
        try:
            others = ray.get(refs, timeout=timeout_s)
        except Exception as exc:  # noqa: BLE001 - any failure of a worker after its last step
            raise WorkerFailed(_which_failed(ray, refs, workers, exc)) from None
        mine = weights_digest(model)
        apart = [o["rank"] for o in others if o["weights"] != mine]
        if apart:  # a checked invariant of data-parallel training: one set of weights
            raise WorkerFailed(f"workers {apart} of {workers} ended with other weights than worker 0; "
                               "nothing was written")
        res.cpu_s += sum(o["cpu_s"] for o in others)
        res.nodes = len({ray.get_runtime_context().get_node_id()} | {o["node"] for o in others})
        log.info("%d workers on %d Ray nodes: %.1f s wall, %.1f CPU s in all", workers, res.nodes,
                 time.perf_counter() - t0, res.cpu_s)
        return model, res
    finally:
        for a in actors:
            ray.kill(a, no_restart=True)
        if pg is not None:
            remove_placement_group(pg)
        if owned:
            ray.shutdown()


def _wait_for_workers(ray, store, refs: list, workers: int) -> None:
    """Return once every worker has reached the rendezvous; a worker that ends before (it died, or failed while
    it started) raises :class:`WorkerFailed`, and so does a wait beyond :data:`START_TIMEOUT_S`."""
    keys = [f"ready{k + 1}" for k in range(len(refs))]
    deadline = time.perf_counter() + START_TIMEOUT_S
    while not store.check(keys):
        ended, _ = ray.wait(refs, num_returns=1, timeout=0.5)
        if ended:
            raise WorkerFailed(_which_failed(ray, refs, workers, RuntimeError("ended before the rendezvous")))
        if time.perf_counter() > deadline:
            raise WorkerFailed(f"the other workers did not start within {START_TIMEOUT_S:.0f} s; nothing was written")


def _cause(exc: BaseException) -> str:
    return error_cause(exc)[:300]


def _which_failed(ray, refs: list, workers: int, exc: BaseException) -> str:
    """A line naming the worker that died or failed (or, if none has ended yet, the error worker 0 saw)."""
    ready, _ = ray.wait(refs, num_returns=len(refs), timeout=10.0)
    for k, ref in enumerate(refs):
        if ref not in ready:
            continue
        try:
            ray.get(ref)
        except Exception as err:  # noqa: BLE001 - reported, not handled
            return (f"worker {k + 1} of {workers} {'died' if 'Died' in type(err).__name__ else 'failed'} "
                    f"({_cause(err)}); the training stopped, nothing was written")
    return f"the training stopped on a failed exchange between workers ({_cause(exc)}); nothing was written"
