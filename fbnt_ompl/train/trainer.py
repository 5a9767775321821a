"""Training loop of a time field (paper eq. 8): seeded pairs, the declared loss terms, schedules and rollback.

Each step draws ``batch_size`` pairs and minimises :class:`~fbnt_ompl.train.losses.StepLoss`, the weighted sum of
the terms that are on (the Eikonal residual of eq. 8, the bounds, the wall-normal and TD terms, each configured by
its section of :class:`~fbnt_ompl.field.train_config.TrainConfig`); the sampler and the miner provide what those
terms need. The loop's own aids: fresh pairs every epoch (``resample``), pairs mined from the field's descents
(``mining``), cosine learning-rate schedule with warm-up (``schedule``), gradient clipping (``grad_clip``), a
progressive speed rising from a blend with the top speed to S* (``progressive_start``) and rollback to the best
state when an epoch's loss spikes (``rollback``). The best state (by epoch loss) is what the loop returns, also
when interrupted with Ctrl-C.

With a :class:`Shard` the same loop is one worker of a data-parallel training (:mod:`fbnt_ompl.train.parallel`
starts the workers and their ``torch.distributed`` process group): each worker draws its share of every epoch's
pairs, mined pairs, TD pairs and path bounds from its own seeded streams, ``DistributedDataParallel`` averages
the gradients, and the epoch loss is averaged over the workers, so that every worker keeps, rolls back and steps
the same weights.
"""

from __future__ import annotations

import copy
import logging
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import torch
from tqdm import tqdm

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.train.sampler import PairSampler
from fbnt_ompl.field.decomposition import Decomposition
from fbnt_ompl.train.mining import DescentMiner
from fbnt_ompl.field.fbnt import TimeField
from fbnt_ompl.field.methods import field_class
from fbnt_ompl.train.losses import StepLoss, pair_loss
from fbnt_ompl.core.world import GridWorld

log = logging.getLogger(__name__)


@dataclass
class TrainResult:
    """What a training run did."""

    seconds: float = 0.0
    """Wall-clock training time in seconds."""
    epochs: int = 0
    """Epochs completed."""
    steps: int = 0
    """Optimiser steps taken."""
    best_loss: float = math.inf
    """Best epoch loss (mean of eq. 8 over the epoch's pairs)."""
    best_epoch: int = -1
    """Epoch of the returned state."""
    rollbacks: int = 0
    """How often the state was rolled back after a loss spike."""
    interrupted: bool = False
    """True when stopped with Ctrl-C."""
    pairs_per_s: float = 0.0
    """Training throughput (pairs per second)."""
    history: list = field(default_factory=list)
    """Epoch losses."""
    held_out: list = field(default_factory=list)
    """Held-out loss after each epoch (``early_stop.pairs`` > 0; empty otherwise)."""
    stopped_early: bool = False
    """True when the held-out loss stopped the training (``early_stop.patience``)."""
    mined_s: float = 0.0
    """Seconds spent mining pairs from descents (part of ``seconds``)."""
    cpu_s: float = 0.0
    """CPU seconds of the training process (what ``TrainConfig.time_budget_s`` counts); of all workers together in
    a data-parallel training."""
    workers: int = 1
    """Data-parallel workers that trained the field (:mod:`fbnt_ompl.train.parallel`)."""
    nodes: int = 1
    """Ray nodes those workers ran on."""


@dataclass(frozen=True)
class Shard:
    """One worker's part of a data-parallel training: worker ``rank`` of ``size``.

    Worker 0's streams are those of a single-worker training (same seeds); worker ``k > 0`` seeds each stream
    from ``(seed, k)``. A worker's share of ``n`` items is ``n // size``, one more for the first ``n % size``
    workers."""

    rank: int = 0
    """This worker's index, 0 to ``size - 1``."""
    size: int = 1
    """Number of workers."""

    def share(self, n: int) -> int:
        """This worker's part of ``n`` items (the parts of all workers sum to ``n``)."""
        return n // self.size + (1 if self.rank < n % self.size else 0)

    def seed(self, seed: int) -> int:
        """The seed of this worker's stream of a training seeded with ``seed``."""
        if self.rank == 0:
            return int(seed)
        return int(np.random.SeedSequence([int(seed), self.rank]).generate_state(1, np.uint64)[0] >> np.uint64(1))


def epoch_pairs(world: GridWorld, cfg: FieldConfig) -> int:
    """Pairs per epoch: ``max(pairs_per_epoch, pairs_per_m2 x free area in m^2)``, at most
    ``max_pairs_per_epoch`` when that is set (the budget rule)."""
    tc = cfg.train
    n = max(int(tc.pairs_per_epoch), int(round(tc.pairs_per_m2 * world.free_area)))
    if tc.max_pairs_per_epoch > 0:
        n = min(n, max(int(tc.max_pairs_per_epoch), int(tc.pairs_per_epoch)))
    return n


def _lr_factor(step: int, total: int, cfg: FieldConfig, frac: float | None = None) -> float:
    """Learning-rate factor at ``step`` of ``total``; ``frac`` (time budget) replaces the fraction of the
    cosine schedule done."""
    tc = cfg.train
    if tc.schedule == "constant":
        return 1.0
    if step < tc.warmup_steps:
        return (step + 1) / tc.warmup_steps
    if frac is None:
        frac = min(1.0, (step - tc.warmup_steps) / max(1, total - tc.warmup_steps))
    lo = tc.lr_final / tc.lr
    return lo + (1 - lo) * 0.5 * (1 + math.cos(math.pi * frac))


def resolve_device(device: str) -> torch.device:
    """``cpu`` or ``cuda`` (InputError when CUDA is asked for but not available)."""
    if device not in ("cpu", "cuda") and not device.startswith("cuda:"):
        raise InputError(f"device '{device}': expected cpu or cuda")
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise InputError(f"device '{device}': CUDA is not available on this machine")
    return torch.device(device)


def build_model(world: GridWorld, cfg: FieldConfig) -> TimeField:
    """Validated config -> decomposition -> untrained field of ``cfg.method`` (:func:`field_class`)."""
    cfg.validate(world.dim)
    torch.manual_seed(cfg.model.seed)
    dec = Decomposition.build(world, cfg.decomposition)
    return field_class(cfg.method)(dec, cfg)


class _Schedule:
    """How far training is (of its steps, or of its CPU-time budget) and the learning rate that follows."""

    def __init__(self, cfg: FieldConfig, total: int, opt: torch.optim.Optimizer, res: TrainResult,
                 shared: bool = False):
        self.cfg, self.total, self.opt, self.res = cfg, total, opt, res
        self.budget = float(cfg.train.time_budget_s)
        self.c0 = time.process_time()
        self.shared = shared and bool(self.budget)

    def done(self) -> float:
        """Fraction of training done: of the steps, or of the time budget (CPU seconds of this process; in a
        data-parallel training those of worker 0, sent to every worker, so that all stop at the same step: every
        worker calls this at the same points of the loop)."""
        if self.budget:
            frac = min(1.0, (time.process_time() - self.c0) / self.budget)
            if self.shared:
                t = torch.tensor([frac], dtype=torch.float64)
                torch.distributed.broadcast(t, 0)
                frac = float(t[0])
            return frac
        return self.res.steps / max(self.total, 1)

    def set_lr(self, done: float) -> None:
        """The learning rate of the next step, ``done`` being :meth:`done` at that step."""
        tc = self.cfg.train
        f = _lr_factor(self.res.steps, self.total, self.cfg, frac=done if self.budget else None)
        for group in self.opt.param_groups:
            group["lr"] = tc.lr * f


def _duration(seconds: float) -> str:
    """``seconds`` as a person reads a duration: ``45 s``, ``7.5 min``, ``2.1 h``."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min" if seconds < 5400 else f"{seconds / 3600:.1f} h"


def expected_seconds(step_loss, sampler, batch: int, steps: int, epochs: int, epoch_pairs: int, device,
                     probes: int = 2) -> float:
    """Seconds a training of ``epochs`` epochs of ``epoch_pairs`` pairs in ``steps`` optimiser steps of
    ``step_loss`` takes on this machine: the sampling of a batch of ``batch`` pairs, timed and scaled to the epochs'
    pairs (a second draw: the first loads compiled code), plus for each step ``probes`` timed forward and backward
    passes on it at the end of training (every term on). The weights are not changed (the gradients are dropped) and ``sampler`` is a stream of its own, so the
    training is the same as without the estimate. Mining rounds and the report come on top."""
    sampler.batch(batch, device=device, needs=step_loss.needs)  # the first draw loads compiled code
    t0 = time.perf_counter()
    b = sampler.batch(batch, device=device, needs=step_loss.needs)
    sampling = (time.perf_counter() - t0) * epoch_pairs / batch  # seconds per epoch
    times = []
    for _ in range(probes + 1):
        t0 = time.perf_counter()
        step_loss(b, 1.0, None).backward()
        times.append(time.perf_counter() - t0)
    step_loss.model.zero_grad(set_to_none=True)
    return steps * float(np.mean(times[1:])) + epochs * sampling  # the first pass loads code and allocates


class EarlyStop:
    """The stop rule of ``train.early_stop`` on a training's held-out losses, one epoch at a time (the training's
    and ``benchmarks/early_stop.py``'s replay of a recorded run)."""

    def __init__(self, es):
        self.es, self.best, self.waited = es, math.inf, 0

    def update(self, loss: float, done: float) -> bool:
        """Take the held-out ``loss`` after an epoch, ``done`` the fraction of training done then; True when training
        should stop before its end: ``patience`` epochs in a row without a fall below ``1 - min_delta`` x the best,
        from ``start`` on."""
        if loss < (1 - self.es.min_delta) * self.best:
            self.best, self.waited = loss, 0
        else:
            self.waited += 1
        return bool(self.es.patience) and self.es.start <= done < 1.0 and self.waited >= self.es.patience


class _HeldOut:
    """The held-out loss after each epoch and the early stop on it (``cfg.train.early_stop``)."""

    def __init__(self, world: GridWorld, model: TimeField, cfg: FieldConfig, seed: int, device, needs: frozenset):
        es = cfg.train.early_stop
        self.rule = EarlyStop(es)
        # a stream of its own (the training's draws are those of a training without it), the same on every worker
        # of a data-parallel training, whose weights are the same: every worker stops at the same epoch; ``needs``:
        # what the step's terms need from a batch
        self.batch = PairSampler(world, model.dec, cfg, seed=seed + 104729).batch(es.pairs, device=device, needs=needs)

    def after_epoch(self, model: TimeField, cfg: FieldConfig, res: TrainResult, done: float) -> bool:
        """Record the held-out loss (per-pair terms at the final speed); True when training should stop before its
        end (``done``: the fraction of training done)."""
        v = float(pair_loss(model, self.batch, cfg).detach())
        res.held_out.append(v)
        return self.rule.update(v, done)


def _keep_best(model, opt, cfg: FieldConfig, res: TrainResult, epoch: int, ep_loss: float, best_state: dict,
               done: float) -> dict:
    """After an epoch: keep its state when it is the best so far (always while the progressive speed still ramps:
    the losses are not comparable then), or roll back to the best state after a loss spike; returns the best
    state."""
    tc = cfg.train
    ramping = tc.progressive_start < 1 and done < tc.progressive_fraction
    if ramping and math.isfinite(ep_loss):  # targets still changing: losses are not comparable
        res.best_loss, res.best_epoch = math.inf, epoch
        best_state = copy.deepcopy(model.state_dict())
    elif not math.isfinite(ep_loss) or (tc.rollback and math.isfinite(res.best_loss)
                                        and ep_loss > tc.rollback * res.best_loss):
        log.warning("epoch %d loss %.4g spiked (best %.4g): rolling back", epoch, ep_loss, res.best_loss)
        model.load_state_dict(best_state)
        opt.state.clear()
        res.rollbacks += 1
    elif ep_loss < res.best_loss:
        res.best_loss, res.best_epoch = ep_loss, epoch
        best_state = copy.deepcopy(model.state_dict())
    return best_state


def train(world: GridWorld, cfg: FieldConfig, device: str = "cpu", progress: bool = True,
          model: TimeField | None = None, shard: Shard | None = None) -> tuple[TimeField, TrainResult]:
    """Train a field for ``world`` per ``cfg``; returns the best state (also after Ctrl-C) and a summary.

    ``progress`` shows a progress bar. With ``cfg.train.time_budget_s`` the run lasts that long (see there).
    Each epoch draws its pairs (with mined pairs when mining is on), takes ``steps_per_epoch`` optimiser steps
    of :class:`~fbnt_ompl.train.losses.StepLoss`, then keeps the best state or rolls back (:func:`_keep_best`).

    ``shard``: run as that worker of a data-parallel training whose ``torch.distributed`` process group is
    initialised (module docstring); every worker takes the same number of steps per epoch, on its share of the
    epoch's pairs; a time budget is worker 0's CPU seconds.
    """
    dev = resolve_device(device)
    tc = cfg.train
    if tc.threads:
        torch.set_num_threads(tc.threads)
    model = (model or build_model(world, cfg)).to(dev)
    sh = shard or Shard()
    budget = float(tc.time_budget_s)
    sampler = PairSampler(world, model.dec, cfg, seed=sh.seed(tc.seed))
    opt = torch.optim.AdamW(model.parameters(), lr=tc.lr, weight_decay=0.0)
    n_all = epoch_pairs(world, cfg)
    scale = n_all / tc.pairs_per_epoch  # the budget's growth with the map, also applied to mining
    steps_per_epoch = math.ceil(n_all / tc.batch_size)
    n_pairs = sh.share(n_all)  # this worker's pairs per epoch
    if n_pairs < steps_per_epoch:
        raise InputError(f"{n_all} pairs per epoch: too few for {sh.size} workers of {steps_per_epoch} steps each")
    total = tc.epochs * steps_per_epoch if not budget else 0
    res = TrainResult(workers=sh.size)
    best_state = copy.deepcopy(model.state_dict())
    gen = torch.Generator(device="cpu").manual_seed(sh.seed(tc.seed))
    t0 = time.perf_counter()
    sched = _Schedule(cfg, total, opt, res, shared=shard is not None)
    data = None
    step_loss = StepLoss(model, world, cfg, dev, share=sh.share)
    path_bounds = "path_bounds" in step_loss.needs
    mc = tc.mining
    miner = DescentMiner(world, cfg.robot_radius, queries=max(1, sh.share(int(round(mc.queries * scale)))),
                         seed=sh.seed(tc.seed + 1), bounds=cfg.speed if path_bounds else None,
                         chains=sh.share(tc.path_bound.chains) if path_bounds else 0
                         ) if mc.fraction > 0 else None
    needs = step_loss.needs
    held = _HeldOut(world, model, cfg, tc.seed, dev, needs) if tc.early_stop.pairs else None
    if shard is not None:
        from torch.nn.parallel import DistributedDataParallel

        step_loss = DistributedDataParallel(step_loss, forward_sync_buffers=False)  # buffers are seeded constants
    bar = tqdm(total=total or None, disable=not progress, unit="step", dynamic_ncols=True, desc="train")
    if progress and shard is None:  # what the user waits for, before the wait
        if budget:
            bar.write(f"train: {model.dec.n_sub} subdomains, epochs of {n_pairs:,} pairs for {budget:g} CPU s",
                      file=sys.stderr)
        else:
            est = expected_seconds(step_loss, PairSampler(world, model.dec, cfg, seed=sh.seed(tc.seed) + 7919),
                                   tc.batch_size, total, tc.epochs, n_pairs, dev)
            bar.write(f"train: {tc.epochs} epochs of {n_pairs:,} pairs ({total:,} steps, {model.dec.n_sub} "
                      f"subdomains): about {_duration(est)} of training steps on this machine (mining rounds, the "
                      "subgoal graph and the report come on top)",
                      file=sys.stderr)
    try:
        if budget:
            log.info("training: epochs of %d pairs for %.0f s", n_pairs, budget)
        else:
            log.info("training: %d epochs of %d pairs (%d steps)", tc.epochs, n_pairs, total)
        epoch = -1
        mine_epoch = None
        while (epoch + 1 < tc.epochs) if not budget else (epoch < 0 or sched.done() < 1.0):
            epoch += 1
            extra = None
            if miner is not None and sched.done() >= mc.start:
                mine_epoch = epoch if mine_epoch is None else mine_epoch
                if (epoch - mine_epoch) % mc.every == 0 or len(miner.pool_s) == 0:
                    tm = time.perf_counter()
                    miner.mine(model)
                    res.mined_s += time.perf_counter() - tm
                    bar.set_description(f"train (mined, {miner.stalled}/{miner.queries} stalled)")
                extra = miner.draw(int(round(mc.fraction * n_pairs)))
            if data is None or tc.resample or extra is not None:
                data = sampler.batch(n_pairs, device=dev, extra=extra, needs=needs)
            perm = torch.randperm(len(data), generator=gen).to(dev)
            tot, cnt = 0.0, 0
            for s in range(steps_per_epoch):
                prog = sched.done()  # once per step: in a data-parallel budget run it is a broadcast
                if budget and s > 0 and prog >= 1.0:  # the budget ends inside this epoch
                    break
                if sh.size == 1:
                    b = data.subset(perm[s * tc.batch_size:(s + 1) * tc.batch_size])
                else:  # the same number of steps on every worker, none empty
                    b = data.subset(perm[s * len(data) // steps_per_epoch:(s + 1) * len(data) // steps_per_epoch])
                sched.set_lr(prog)
                bounds = None
                if miner is not None and miner.refiner is not None:
                    bounds = tuple(torch.as_tensor(x, dtype=data.qs.dtype, device=dev)
                                   for x in miner.draw_bounds(sh.share(tc.path_bound.pairs)))
                loss = step_loss(b, prog, bounds)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                if tc.grad_clip > 0:
                    torch.nn.utils.clip_grad_norm_(model.parameters(), tc.grad_clip)
                opt.step()
                res.steps += 1
                lv = float(loss.detach())
                tot += lv * len(b)
                cnt += len(b)
                el = time.perf_counter() - t0
                bar.update(1)
                bar.set_postfix(loss=f"{lv:.4f}", pairs_s=f"{res.steps * tc.batch_size / max(el, 1e-9):.0f}",
                                epoch=epoch)
            if shard is not None:  # the epoch loss of all workers' pairs: every worker keeps or rolls back alike
                both = torch.tensor([tot, float(cnt)], dtype=torch.float64)
                torch.distributed.all_reduce(both)
                tot, cnt = float(both[0]), int(both[1])
            ep_loss = tot / max(cnt, 1)
            best_state = _keep_best(model, opt, cfg, res, epoch, ep_loss, best_state, sched.done())
            res.history.append(ep_loss)
            res.epochs = epoch + 1
            log.debug("epoch %d loss %.5f", epoch, ep_loss)
            if held is not None and held.after_epoch(model, cfg, res, sched.done()):
                res.stopped_early = True
                log.info("held-out loss %.4g not below %.4g for %d epochs: stopping after epoch %d",
                         res.held_out[-1], held.rule.best, held.rule.waited, epoch)
                break
    except KeyboardInterrupt:
        res.interrupted = True
        log.warning("interrupted after %d steps: keeping the best state (epoch %d, loss %.4g)",
                    res.steps, res.best_epoch, res.best_loss)
    finally:
        bar.close()
    model.load_state_dict(best_state)
    res.seconds = time.perf_counter() - t0
    res.cpu_s = time.process_time() - sched.c0
    res.pairs_per_s = res.steps * tc.batch_size / max(res.seconds, 1e-9)
    model.eval()
    return model, res
