"""Where one optimiser step of the default training goes, per map: the loss's terms, the sampling, the padding.

For each map: CPU milliseconds of one forward and backward pass of the step's loss at the end of training (every
term on), of the per-pair terms alone and of the TD term alone, of drawing a batch, and how many times the active
(point, subdomain) pairs one padded block of every subdomain would hold and the blocks evaluated hold
(:meth:`~fbnt_ompl.field.network.SubdomainEncoders.forward_grouped`); minimum over ``--repeats`` after a warm-up,
one torch thread. The untrained field of the default config: the cost of a step does not depend on the weights. The per-pair
terms are split into the field's forward pass with its input gradients (``time_and_speed``, the graph kept for the
backward) and the rest; beside them the compiled inference twin's embedding with its Jacobian on the same points
(numba, scalar loops: what a hand-written kernel of the same arithmetic costs without vector instructions). Under the
table, this core's rates on the shapes of the field's layers (``torch.bmm`` of the hidden width on the padded rows of
a subdomain, a large matmul, ``torch.sin``)::

    python benchmarks/step_cost.py --maps small_house willow_garage den520d
"""

from __future__ import annotations

import argparse
import sys
import time

import torch

from fbnt_ompl.bench.machine import machine_line
from fbnt_ompl.bench.tables import md_table
from fbnt_ompl.core.maps import load_map
from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.train.losses import StepLoss, pair_loss
from fbnt_ompl.train.losses.term import Evaluation
from fbnt_ompl.train.sampler import PairSampler
from fbnt_ompl.train.trainer import build_model


def cpu_ms(f, repeats: int) -> float:
    """Least CPU milliseconds of ``f()`` over ``repeats`` calls after one warm-up call."""
    f()
    best = float("inf")
    for _ in range(repeats):
        t0 = time.process_time()
        f()
        best = min(best, time.process_time() - t0)
    return 1e3 * best


def row(name: str, batch: int, repeats: int) -> list:
    world = load_map(name)
    cfg = FieldConfig()
    model = build_model(world, cfg)
    loss = StepLoss(model, world, cfg)
    sampler = PairSampler(world, model.dec, cfg, seed=0)
    b = sampler.batch(batch, needs=loss.needs)
    td = next(t for t in loss.terms if t.key == "td")
    at_end = Evaluation(None, None, None, None, None, blend=1.0, progress=1.0)
    step = cpu_ms(lambda: loss(b, 1.0).backward(), repeats)
    pairs = cpu_ms(lambda: pair_loss(model, b, cfg).backward(), repeats)
    forward = cpu_ms(lambda: model.time_and_speed(b.qs, b.qg, create_graph=True, with_grads=True), repeats)
    points = torch.cat([b.qs, b.qg]).double().numpy()  # [2N, d]
    twin = cpu_ms(lambda: model.fast.embed_np(points), repeats)
    td_ms = cpu_ms(lambda: td.loss(model, at_end, b, None).backward(), repeats)
    draw = cpu_ms(lambda: sampler.batch(batch, needs=loss.needs), repeats)
    _, sub, _ = model._pairs(model.dec, torch.cat([b.qs, b.qg]))  # [P] the active pairs' subdomains
    counts = torch.bincount(sub, minlength=model.dec.n_sub)  # [n_sub]
    m = int(counts.max())
    one = model.dec.n_sub * m  # rows of one padded block
    blocks = model.encoders._blocks(counts, m, len(sub))  # None: one block
    rows = one if blocks is None else sum(len(subs) * mb for subs, _, _, mb in blocks)
    return [name, model.dec.n_sub, f"{step:.0f}", f"{pairs:.0f}", f"{forward:.0f}", f"{pairs - forward:.0f}",
            f"{twin:.0f}", f"{td_ms:.0f}", f"{draw:.0f}", f"{one / len(sub):.2f}x",
            f"{rows / len(sub):.2f}x"], m


def rates(rows: int, width: int, repeats: int) -> str:
    """This core's GFLOP/s on a subdomain-batched layer (``rows`` padded rows per subdomain, ``width`` wide) and on a
    large matmul, and its sines per second."""
    x, w = torch.randn(32, rows, width), torch.randn(32, width, width)
    a = torch.randn(2048, 2048)
    v = torch.randn(1_000_000)
    layer = 2 * 32 * rows * width * width / (cpu_ms(lambda: torch.bmm(x, w), repeats * 10) * 1e6)
    big = 2 * 2048 ** 3 / (cpu_ms(lambda: a @ a, repeats) * 1e6)
    sines = v.numel() / (cpu_ms(lambda: torch.sin(v), repeats * 10) * 1e6)
    return (f"this core: {layer:.0f} GFLOP/s on a layer of 32 subdomains x {rows} rows x {width} wide (torch.bmm), "
            f"{big:.0f} GFLOP/s on a 2048^2 matmul, {sines:.2f} G sines/s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", nargs="+", default=["small_house", "willow_garage", "den520d"])
    ap.add_argument("--batch", type=int, default=FieldConfig().train.batch_size, help="pairs per step")
    ap.add_argument("--repeats", type=int, default=4)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    head = ["map", "subdomains", "step ms", "per-pair terms ms", "of it: forward + input gradients", "backward",
            "compiled twin's embedding + Jacobian", "TD term ms", "drawing a batch ms",
            "one block's rows / active pairs", "rows evaluated / active pairs"]
    rows = [row(m, args.batch, args.repeats) for m in args.maps]
    print(md_table(head, [r for r, _ in rows]))
    print(f"\nbatch {args.batch} pairs, CPU ms, least of {args.repeats}; "
          f"{rates(rows[0][1], FieldConfig().model.hidden[0], args.repeats)}; {machine_line()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
