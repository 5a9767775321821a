"""Training throughput (pairs/s per optimiser step): active-subdomain vs dense evaluation.

Active: each point goes only through the (at most 2^d) subdomains whose box contains it, packed per
subdomain and evaluated with bmm. Dense: every point through every kept subdomain. Both compute the
same loss (paper eq. 8) with the same double backward; only the evaluation layout differs.

    python benchmarks/throughput.py --map small_house [--grids 4 8 12] [--batch 2000] [--steps 5]
"""

from __future__ import annotations

import argparse
import sys
import time

import torch

from fbnt_ompl.bench.machine import machine_line
from fbnt_ompl.core.maps import load_map
from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.train.losses import pair_loss
from fbnt_ompl.train.sampler import PairSampler
from fbnt_ompl.train.trainer import build_model


def step_rate(model, batches, cfg, dense: bool, steps: int) -> float:
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
    for b in batches[:2]:  # warm-up
        loss = pair_loss(model, b, cfg, dense=dense)
        opt.zero_grad()
        loss.backward()
        opt.step()
    t0 = time.perf_counter()
    n = 0
    for b in batches[2:2 + steps]:
        loss = pair_loss(model, b, cfg, dense=dense)
        opt.zero_grad()
        loss.backward()
        opt.step()
        n += len(b)
    return n / (time.perf_counter() - t0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default="small_house")
    ap.add_argument("--grids", type=int, nargs="+", default=[4, 8, 12])
    ap.add_argument("--batch", type=int, default=2000)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    world = load_map(args.map)
    print(machine_line())
    print(f"map {world.name}, batch {args.batch} pairs, {args.steps} timed steps, {args.threads} thread(s)")
    print(f"{'grid':>6} {'kept':>5} {'params':>7} {'active pairs/s':>15} {'dense pairs/s':>14} {'speed-up':>9}")
    for n in args.grids:
        cfg = FieldConfig()
        cfg.decomposition.subdomains = (n,) * world.dim
        model = build_model(world, cfg)
        sampler = PairSampler(world, model.dec, cfg, seed=0)
        batches = [sampler.batch(args.batch) for _ in range(args.steps + 2)]
        act = step_rate(model, batches, cfg, False, args.steps)
        den = step_rate(model, batches, cfg, True, args.steps)
        grid = "x".join([str(n)] * world.dim)
        print(f"{grid:>6} {model.dec.n_sub:>5} {model.n_params():>7} {act:>15.0f} {den:>14.0f} {act / den:>8.1f}x",
              flush=True)
    # fast inference path used by planners: one query (2 points) per call, as in a descent step
    cfg = FieldConfig()
    model = build_model(world, cfg)
    pts = PairSampler(world, model.dec, cfg, seed=1).points_free(2000)
    a, b = pts[:1000], pts[1000:]
    best = []
    for _ in range(3):
        t0 = time.perf_counter()
        for i in range(1000):
            model.time_and_grad(a[i:i + 1], b[i:i + 1])
        best.append((time.perf_counter() - t0) / 1000 * 1e6)
    t0 = time.perf_counter()
    model.time_and_grad(a, b)
    batched = (time.perf_counter() - t0) / 1000 * 1e6
    print(f"time_and_grad (default {'x'.join(map(str, model.dec.counts))} field, {model.n_params()} params): "
          f"{min(best):.0f} us per call for 1 point pair (best of 3 x 1000 calls), "
          f"{batched:.1f} us per pair batched x1000")
    return 0


if __name__ == "__main__":
    sys.exit(main())
