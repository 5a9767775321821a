"""Train a field with default settings and print its figures and the machine.

    python benchmarks/train_field.py --map small_house [--robot-radius 0.2] [--queries 200] [--query-seed 1]
                                     [--epochs N] [--subdomains 7x4] [-o model.pt] [--json out.json]

Figures: parameter count, subdomains kept, training time, Eikonal residual on held-out pairs,
relative error of T against FMM travel times (scikit-fmm, same speed model) on 200 seeded pairs,
and the fraction of seeded queries (``sample_queries(world, r, n, seed)``) solved with
Validator-valid paths extracted by the field's bidirectional descent (no repair).
"""

from __future__ import annotations

import argparse
import logging
import os
import platform
import subprocess
import sys
import time


import torch

from fbnt_ompl.field.checkpoint import save_field
from fbnt_ompl.train.options import parse_subdomains
from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.evaluate.report import format_report, full_report
from fbnt_ompl.train.trainer import train
from fbnt_ompl.core.io import write_json
from fbnt_ompl.core.maps import load_map


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            names = [ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")]
        cpu = names[0] if names else cpu
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} CPUs, torch {torch.__version__}, {torch.get_num_threads()} thread(s)"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default="small_house")
    ap.add_argument("--robot-radius", type=float, default=0.2)
    ap.add_argument("--queries", type=int, default=200)
    ap.add_argument("--query-seed", type=int, default=1)
    ap.add_argument("--epochs", type=int, default=None)
    ap.add_argument("--subdomains", default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-o", "--output", default=None, help="also save the trained field here")
    ap.add_argument("--json", default=None, help="also write the figures as JSON here")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    world = load_map(args.map)
    cfg = FieldConfig(robot_radius=args.robot_radius)
    if args.epochs is not None:
        cfg.train.epochs = args.epochs
    if args.subdomains:
        sub = parse_subdomains(args.subdomains)
        cfg.decomposition.subdomains = sub * world.dim if len(sub) == 1 else sub
    cfg.train.seed = cfg.model.seed = args.seed
    cfg.validate(world.dim)
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip()
    except OSError:
        commit = "?"
    model, res = train(world, cfg, progress=not args.no_progress)
    t0 = time.perf_counter()
    rep = full_report(model, world, res, n_queries=args.queries, query_seed=args.query_seed)
    rep["report_s"] = round(time.perf_counter() - t0, 1)
    rep["machine"] = machine()
    rep["commit"] = commit
    rep["command"] = "python benchmarks/train_field.py " + " ".join(argv if argv is not None else sys.argv[1:])
    print(format_report(rep))
    print(f"machine: {rep['machine']}; commit {commit}; report took {rep['report_s']} s")
    if args.output:
        save_field(args.output, model, world, extra={"report": rep})
    if args.json:
        write_json(args.json, rep)
    return 0


if __name__ == "__main__":
    sys.exit(main())
