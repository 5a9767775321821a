"""Data-parallel training of one field (``fbnt-ompl train --workers N``): time per epoch, the loss curve against one
worker's, and the field each worker count makes.

    python benchmarks/parallel_training.py --map small_house --workers 1 2 --report-queries 200
    python benchmarks/parallel_training.py --map den520d --epochs 3 --workers 1 2 --report-queries 0
    python benchmarks/parallel_training.py --map small_house --epochs 20 --workers 4 --address 127.0.0.1:6390

For each seed (``--seeds``, default 0) and worker count it trains the map's default field (``--epochs`` overrides
the config's) and prints
wall and CPU seconds per epoch (CPU of all workers), seconds of mining, the epoch losses against the first row's
of the same seed (the largest and the mean relative difference over the epochs after the first tenth; with several seeds also
one worker's gap between seeds, the noise), the loss on
8,000 held-out pairs, and with ``--report-queries`` the planner's and the field's own descent's success (200
seeded queries, validator-checked) and T against FMM. Then the scaling on paper: per step, worker 0's compute
(measured with one worker, divided by N) against a ring all-reduce of the gradients (``2 (N - 1) / N x 4 bytes
x parameters`` per worker per step, plus a latency per hop) at several network speeds, the speed that keeps the
exchange under a tenth of the compute, and the full training's time that follows (``--full-epochs``, default the
config's). ``--address`` trains on a running Ray cluster (for a simulated two-node one: two ``ray start`` on this
machine, README of the benchmarks). ``--out FILE.json`` keeps every figure.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from fbnt_ompl.bench.machine import machine_line
from fbnt_ompl.bench.tables import md_head, md_row
from fbnt_ompl.cli.commands import add_settings_arguments
from fbnt_ompl.core.io import write_json
from fbnt_ompl.core.maps import load_map
from fbnt_ompl.field.config import method_config
from fbnt_ompl.train.options import read_field_config
from fbnt_ompl.train.trainer import build_model, epoch_pairs

NETWORKS_GBIT = (1.0, 10.0, 25.0, 100.0)
"""Network speeds of the scaling table (Gbit/s)."""

HOP_LATENCY_S = 50e-6
"""Latency per hop of the ring all-reduce on a data-centre network (seconds)."""


def run(world, cfg, workers: int, address, report_queries: int, held) -> dict:
    """Train with ``workers`` workers; the timings, losses and (with ``report_queries``) the field's figures."""
    from fbnt_ompl.evaluate.report import full_report
    from fbnt_ompl.train.losses import pair_loss
    from fbnt_ompl.train.parallel import train_parallel

    t0 = time.perf_counter()
    model, res = train_parallel(world, cfg, workers, address=address, progress=False)
    wall = time.perf_counter() - t0
    out = {"workers": workers, "nodes": res.nodes, "wall_s": round(wall, 2), "train_s": round(res.seconds, 2),
           "cpu_s": round(res.cpu_s, 2),
           "epochs": res.epochs, "steps": res.steps, "mined_s": round(res.mined_s, 2),
           "s_per_epoch": res.seconds / max(res.epochs, 1), "cpu_per_epoch": res.cpu_s / max(res.epochs, 1),
           "best_loss": res.best_loss, "history": res.history,
           "held_out_loss": float(pair_loss(model, held, cfg).detach())}
    if report_queries:
        rep = full_report(model, world, res, n_queries=report_queries)
        out["planner_success"] = rep["success_guarded"]["success"]
        out["field_success"] = rep["success_field"]["success"]
        out["eq9_success"] = rep["success"]["success"]
        out["fmm_error_median"] = rep["fmm_relative_error"]["median"]
        out["eikonal_mean"] = rep["eikonal_residual"]["mean"]
    return out


def curve_gap(a: list, b: list) -> tuple[float, float]:
    """Largest and mean relative difference of two epoch-loss curves after their first tenth (the warm-up)."""
    n = min(len(a), len(b))
    lo = n // 10
    x, y = np.asarray(a[lo:n]), np.asarray(b[lo:n])
    if not len(x):
        return float("nan"), float("nan")
    rel = np.abs(y - x) / np.abs(x)
    return float(rel.max()), float(rel.mean())


def gap_text(a: list, b: list) -> str:
    top, mean = curve_gap(a, b)
    return f"{100 * top:.1f} / {100 * mean:.1f} %"


def step_costs(world, cfg, repeats: int = 6) -> tuple[float, float]:
    """One worker's optimiser step as ``per_pair x batch + fixed`` seconds, fitted to steps of the full batch and
    of a quarter and a sixteenth of it (median of ``repeats`` steps each, no mining); returns ``(per_pair, fixed)``."""
    import torch

    from fbnt_ompl.train.sampler import PairSampler
    from fbnt_ompl.train.losses import pair_loss

    model = build_model(world, cfg)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.train.lr)
    sampler = PairSampler(world, model.dec, cfg, seed=5)
    sizes, times = [], []
    for b in (cfg.train.batch_size, cfg.train.batch_size // 4, cfg.train.batch_size // 16):
        batch = sampler.batch(max(b, 1))
        dt = []
        for k in range(repeats + 1):
            t0 = time.perf_counter()
            loss = pair_loss(model, batch, cfg, progress=0.5)  # the per-pair terms (no TD, no mining)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            if k:  # the first is a warm-up
                dt.append(time.perf_counter() - t0)
        sizes.append(len(batch))
        times.append(float(np.median(dt)))
    per_pair, fixed = np.polyfit(sizes, times, 1)
    return float(per_pair), float(max(fixed, 0.0))


def scaling(per_pair: float, fixed: float, batch: int, params: int, steps_per_epoch: int, epochs: int
            ) -> list[dict]:
    """Per worker count and network speed: a step's compute (``per_pair x batch / N + fixed``), its ring all-reduce,
    the training time and the speed-up over one worker."""
    rows = []
    grad_bytes = 4 * params
    one = per_pair * batch + fixed
    for n in (8, 16, 32, 64):
        compute = per_pair * batch / n + fixed
        for gbit in NETWORKS_GBIT:
            comm = 2 * (n - 1) / n * grad_bytes * 8 / (gbit * 1e9) + 2 * (n - 1) * HOP_LATENCY_S
            total = (compute + comm) * steps_per_epoch * epochs
            rows.append({"workers": n, "gbit_s": gbit, "compute_ms": 1e3 * compute, "allreduce_ms": 1e3 * comm,
                         "training_min": total / 60, "speedup": one / (compute + comm)})
    return rows


def compute_bound_gbit(compute_s: float, params: int, n: int) -> float:
    """Network speed (Gbit/s) at which the all-reduce's transfer takes a tenth of a step's compute ``compute_s``
    at ``n`` workers (latency aside)."""
    return 2 * (n - 1) / n * 4 * params * 8 / (0.1 * compute_s) / 1e9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--map", default="small_house")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--epochs", type=int, default=None, help="epochs of each training (default: the config's)")
    ap.add_argument("--full-epochs", type=int, default=None, help="epochs of the projected full training")
    ap.add_argument("--config", default=None, metavar="FIELD.yaml", help="a FieldConfig YAML (default: the defaults)")
    add_settings_arguments(ap, "robot_radius")
    ap.add_argument("--report-queries", type=int, default=0)
    ap.add_argument("--address", default=None, help="a running Ray cluster's address")
    ap.add_argument("--out", default=None, metavar="FILE.json")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    from fbnt_ompl.train.sampler import PairSampler

    world = load_map(args.map)
    cfg = read_field_config(args.config) if args.config else method_config("fbnt")
    cfg.robot_radius = args.robot_radius
    full_epochs = args.full_epochs or cfg.train.epochs
    if args.epochs is not None:
        cfg.train.epochs = args.epochs
    cfg.validate(world.dim)
    model = build_model(world, cfg)
    held = PairSampler(world, model.dec, cfg, seed=99).batch(8000)
    params = model.n_params()
    steps = int(np.ceil(epoch_pairs(world, cfg) / cfg.train.batch_size))
    print(machine_line())
    print(f"{world.name}: {params:,} parameters ({model.dec.n_sub} subdomains), {steps} steps of "
          f"{cfg.train.batch_size} pairs per epoch, {cfg.train.epochs} epochs; all-reduce {4 * params / 1e6:.2f} MB "
          f"per step; cluster: {args.address or 'local Ray'}")
    rows = []
    for seed in args.seeds:
        cfg.train.seed = cfg.model.seed = seed
        for n in args.workers:
            rows.append({"seed": seed, **run(world, cfg, n, args.address, args.report_queries, held)})
    print("\n" + md_head(["seed", "workers (nodes)", "s / epoch", "CPU s / epoch", "mining s", "speed-up", "best loss",
                          "curve gap vs the seed's first row (max / mean)", "held-out loss", "planner",
                          "field's own descent", "eq. 9 alone", "T vs FMM median"]))
    for r in rows:
        base = next(b for b in rows if b["seed"] == r["seed"])
        fig = ([f"{100 * r['planner_success']:.1f} %", f"{100 * r['field_success']:.1f} %",
                f"{100 * r['eq9_success']:.1f} %", f"{r['fmm_error_median']:.3f}"] if "planner_success" in r
               else ["-"] * 4)
        print(md_row([r["seed"], f"{r['workers']} ({r['nodes']})", f"{r['s_per_epoch']:.2f}",
                      f"{r['cpu_per_epoch']:.2f}", f"{r['mined_s']:.1f}", f"{base['s_per_epoch'] / r['s_per_epoch']:.2f}x",
                      f"{r['best_loss']:.4f}", gap_text(base["history"], r["history"]), f"{r['held_out_loss']:.4f}",
                      *fig]))
    first = [r for r in rows if r["workers"] == args.workers[0]]
    if len(first) > 1:
        print(f"noise: {args.workers[0]} worker(s), seeds {args.seeds[1:]} against seed {args.seeds[0]}: curve gap "
              + ", ".join(gap_text(first[0]["history"], r["history"]) + " (max / mean)" for r in first[1:])
              + "; held-out loss " + ", ".join(f"{r['held_out_loss']:.4f}" for r in first))
    per_pair, fixed = step_costs(world, cfg)
    b = cfg.train.batch_size
    table = scaling(per_pair, fixed, b, params, steps, full_epochs)
    print(f"\nscaling on paper ({full_epochs} epochs of {steps} steps; one worker's step {1e3 * (per_pair * b + fixed):.1f} "
          f"ms = {1e6 * per_pair:.1f} us x {b} pairs + {1e3 * fixed:.1f} ms fixed, the pairs split over N; ring "
          f"all-reduce of {4 * params / 1e6:.2f} MB, {1e6 * HOP_LATENCY_S:.0f} us per hop; mining not counted):")
    print(md_head(["workers", "network", "compute / step", "all-reduce / step", "training", "speed-up"]))
    for t in table:
        print(md_row([t["workers"], f"{t['gbit_s']:g} Gbit/s", f"{t['compute_ms']:.2f} ms", f"{t['allreduce_ms']:.2f} ms",
                      f"{t['training_min']:.1f} min", f"{t['speedup']:.1f}x"]))
    print("network that keeps the exchange under a tenth of the compute: " + ", ".join(
        f"{n} workers {compute_bound_gbit(per_pair * b / n + fixed, params, n):.1f} Gbit/s" for n in (8, 16, 32, 64)))
    one = next((r for r in rows if r["workers"] == 1), None)
    if one is not None:
        rate = one["train_s"] / max(one["epochs"], 1)
        print(f"one worker, {full_epochs} epochs at the measured epochs' rate (mining included): "
              f"{rate * full_epochs / 3600:.2f} h")
    if args.out:
        write_json(args.out, {"machine": machine_line(), "map": world.name, "parameters": params,
                              "steps_per_epoch": steps, "rows": rows, "scaling": table,
                              "step_per_pair_s": per_pair, "step_fixed_s": fixed,
                              "address": args.address})
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
