"""``fbnt-ompl train MAP -o MODEL.pt`` and ``fbnt-ompl diagnose``: the field's sub-commands.

:mod:`fbnt_ompl.cli.commands` adds their arguments (:func:`add_train_arguments`, :func:`add_diagnose_arguments`)
and calls :func:`run_train` / :func:`run_diagnose`.
"""

from __future__ import annotations

import argparse
import json
import logging
from dataclasses import fields

from fbnt_ompl.cli.args import ROBOT_RADIUS, add_map_arguments, count, load_map_from_args, robot_radius, seed
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.train.options import TrainOptions

log = logging.getLogger(__name__)


def add_train_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``train``: MAP, -o MODEL, robot radius, subdomains, epochs, seed, device, report size."""
    add_map_arguments(parser)
    parser.add_argument("-o", "--output", required=True, metavar="MODEL.pt", help="where to write the trained field")
    parser.add_argument("--robot-radius", type=robot_radius, default=ROBOT_RADIUS,
                        help=f"robot radius in metres (default {ROBOT_RADIUS:g})")
    for f in fields(TrainOptions):  # the training options, declared once (train.options.TrainOptions)
        meta = dict(f.metadata)
        kind = f.name.replace("_", " ")
        if "range" in meta:
            meta["type"] = count(kind, *meta.pop("range"))
        parser.add_argument("--" + f.name.replace("_", "-"), default=None, **meta)
    parser.add_argument("--address", default=None, metavar="ADDR",
                        help="with --workers: the Ray cluster's address (default RAY_ADDRESS, else a local Ray)")
    parser.add_argument("--seed", type=seed, default=0, help="seed of weights and training pairs (default 0)")
    parser.add_argument("--device", default="cpu", help="cpu or cuda (default cpu)")
    parser.add_argument("--report-queries", type=count("report queries", 0), default=100,
                        help="seeded queries for the success-rate report (0 = skip the report)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def config_from_args(args: argparse.Namespace, dim: int) -> FieldConfig:
    """FieldConfig from parsed ``train`` arguments (validated): the flags as :class:`TrainOptions`."""
    options = TrainOptions(**{f.name: getattr(args, f.name, None) for f in fields(TrainOptions)})
    return options.resolve(dim, robot_radius=args.robot_radius, seed=args.seed)


def run_train(args: argparse.Namespace) -> int:
    """Train (data-parallel with ``--workers``), save and report; returns the exit code (0). Bad input raises
    InputError, a failed worker :class:`~fbnt_ompl.core.errors.WorkerFailed`."""
    from fbnt_ompl.train.trainer import resolve_device
    from fbnt_ompl.core.io import check_output_file

    check_output_file(args.output, "-o")
    workers = args.workers or 1
    if args.address and workers == 1:
        raise InputError("--address: a training runs on a Ray cluster only with --workers N (N >= 2)")
    if workers > 1 and args.device != "cpu":
        raise InputError(f"--workers {workers}: data-parallel training runs on CPUs; leave out --device {args.device}")
    resolve_device(args.device)
    world = load_map_from_args(args)
    cfg = config_from_args(args, world.dim)
    from fbnt_ompl.pipeline import train_and_save

    trained = train_and_save(world, cfg, args.output, args.report_queries, device=args.device,
                             progress=not args.no_progress, workers=workers, address=args.address)
    if trained.report is not None:
        from fbnt_ompl.evaluate.report import format_report

        print(json.dumps(trained.report, indent=1, default=float) if args.json else format_report(trained.report))
    return 0


def add_diagnose_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``diagnose``: MAP, --model, queries, seed, output folder, figure limit."""
    add_map_arguments(parser)
    parser.add_argument("--model", required=True, metavar="MODEL.pt", help="a checkpoint from 'fbnt-ompl train'")
    parser.add_argument("--queries", type=count("number of queries"), default=200, help="seeded queries (default 200)")
    parser.add_argument("--seed", type=seed, default=0, help="query seed (default 0)")
    parser.add_argument("--out", required=True, metavar="DIR", help="folder for summary.json and one figure per failure")
    parser.add_argument("--max-figures", type=count("max figures", 0), default=30, help="figures at most (default 30; 0 = none)")


def run_diagnose(args: argparse.Namespace) -> int:
    """Descend seeded queries as the planner does, classify each failure, draw a figure per failed query."""
    from fbnt_ompl.field.checkpoint import load_field
    from fbnt_ompl.descent.options import DescentOptions
    from fbnt_ompl.evaluate.diagnose import count_kinds, plot_failure
    from fbnt_ompl.evaluate.report import by_range, format_ranges, judge_queries
    from fbnt_ompl.core.geodesic import geodesic_lengths
    from fbnt_ompl.core.io import check_output_dir, write_json
    from fbnt_ompl.core.queries import sample_queries
    from fbnt_ompl.core.validate import Validator

    out = check_output_dir(args.out, "--out")
    world = load_map_from_args(args)
    model = load_field(args.model, world)
    out.mkdir(parents=True, exist_ok=True)
    r = model.cfg.robot_radius
    v = Validator(world, r)
    q = sample_queries(world, r, args.queries, seed=args.seed, collision=v.collision)
    d = world.dim
    lengths = geodesic_lengths(world, r, q[:, :d], q[:, d:])
    res, _, ok, kinds, _ = judge_queries(model, world, q, v, DescentOptions.field_only())
    failed = [i for i in range(len(q)) if not ok[i]]
    drawn = []
    if world.dim == 2:
        for i in failed[: max(args.max_figures, 0)]:
            name = f"query_{i:03d}_{kinds[i].replace(' ', '_')}.png"
            plot_failure(world, model, q[i, :d], q[i, d:], res.traces[i], kinds[i], out / name,
                         title=f"{world.name} query {i}: {kinds[i]} (geodesic {lengths[i]:.1f} m)")
            drawn.append(name)
    summary = {"map": world.name, "model": str(args.model), "queries": len(q), "seed": args.seed,
               "solved": int(ok.sum()), "failure_kinds": count_kinds(kinds), "by_range": by_range(ok, lengths),
               "failed": [{"query": i, "kind": kinds[i], "geodesic_m": float(lengths[i]), "start": q[i, :d].tolist(),
                           "goal": q[i, d:].tolist()} for i in failed], "figures": drawn}
    write_json(out / "summary.json", summary)
    print(f"{world.name}: {int(ok.sum())}/{len(q)} solved; failures "
          + ", ".join(f"{k} {n}" for k, n in summary["failure_kinds"].items()))
    print("by geodesic length: " + format_ranges(summary["by_range"]))
    print(f"{len(drawn)} figures and summary.json in {out}")
    return 0
