"""The ``fbnt-ompl`` command line. Bad input: one line on stderr and exit code 2, never a traceback.

Exit codes: 0 done; 1 ``validate`` found invalid paths, ``sweep`` tasks failed or a worker of a data-parallel
``train`` failed; 2 bad input (a file, value or option);
3 an internal error (a bug: rerun with ``--debug`` for the traceback); 130 interrupted (Ctrl-C).
Output paths are checked before any long work, and every file is written atomically.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Optional, Sequence

from fbnt_ompl.cli.args import (add_map_arguments, count, heuristic_scale, is_count,
                                load_map_from_args, number, queries_or_count, robot_radius, seed, time_limit)
from fbnt_ompl.core.shipped import data_dir
from fbnt_ompl.core.errors import InputError, WorkerFailed
from fbnt_ompl.core.interrupt import ctrl_c_deferred

log = logging.getLogger("fbnt_ompl")

EXIT_SOME_FAILED = 1
"""The command ran, and some of its results failed: ``validate`` found invalid paths, ``sweep`` tasks failed
(those run again on the next run of the spec), or a worker of a data-parallel ``train`` failed (nothing written)."""
EXIT_INPUT = 2
"""Bad input."""
EXIT_INTERNAL = 3
"""An internal error."""
EXIT_INTERRUPTED = 130
"""Interrupted by Ctrl-C (128 + SIGINT)."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``fbnt-ompl: error: ...``, exit code 2) instead of the usage block."""

    def error(self, message: str):  # noqa: D102
        print(f"fbnt-ompl: error: {message} (see '{self.prog} --help')", file=sys.stderr)
        raise SystemExit(EXIT_INPUT)


def cmd_maps(args) -> int:
    from fbnt_ompl.core.maps import list_maps

    rows = list_maps()
    print(f"{'name':<14} {'extent [m]':<16} {'free [m^2]':>10}  source")
    for r in rows:
        ext = " x ".join(f"{e:.1f}" for e in r["extent_m"])
        print(f"{r['name']:<14} {ext:<16} {r['free_area']:>10.1f}  {r['source']}")
    return 0


def cmd_show(args) -> int:
    from fbnt_ompl.core.plot import check_figure_path, plot_world

    check_figure_path(args.output, "-o")
    world = load_map_from_args(args)
    plot_world(world, args.output, title=f"{world.name}: {world.free_area:.1f} m^{world.dim} free")
    print(f"wrote {args.output}")
    return 0


def _queries_from_args(args, world, collision=None):
    """The queries ``[n, 2d]`` of ``--start/--goal`` or ``--queries N|FILE`` (not yet checked against the map);
    seeded ones are sampled with ``collision`` (built when None)."""
    import numpy as np

    from fbnt_ompl.core.queries import load_queries, sample_queries

    d = world.dim
    if args.start is not None or args.goal is not None:
        if args.start is None or args.goal is None:
            raise InputError("give both --start and --goal")
        if len(args.start) != d or len(args.goal) != d:
            raise InputError(f"--start/--goal need {d} coordinates each for this {d}D map")
        return np.array([list(args.start) + list(args.goal)], float)
    if args.queries is not None:
        if is_count(args.queries):
            return sample_queries(world, args.robot_radius, int(args.queries), seed=args.seed, collision=collision)
        return load_queries(args.queries, world)
    raise InputError("give --start X Y --goal X Y, or --queries FILE|N")


def cmd_plan(args) -> int:
    from fbnt_ompl.core.io import check_output_file, write_json
    from fbnt_ompl.ompl.registry import FIELD_PLANNERS, GRID_PLANNERS
    from fbnt_ompl.ompl.session import PlanSession, plan_summary

    if args.json:
        check_output_file(args.json, "--json")
    if args.plot:
        from fbnt_ompl.core.plot import check_figure_path

        check_figure_path(args.plot, "--plot")
    world = load_map_from_args(args)
    from fbnt_ompl.core.collision import CollisionModel

    collision = CollisionModel(world, args.robot_radius)  # one FCL model for the queries and the scene
    queries = _queries_from_args(args, world, collision)
    options = {}
    if args.planner in GRID_PLANNERS:
        options["speed_model"] = args.fmm_speed
    if args.refine and args.no_refine:
        raise InputError("give --refine or --no-refine, not both")
    if args.no_refine and args.planner not in FIELD_PLANNERS:
        raise InputError(f"--no-refine: {args.planner} does not refine its paths unless --refine is given")
    if args.planner in FIELD_PLANNERS:  # the descent flags (refine goes through the session: NAME+refine too)
        from fbnt_ompl.descent.options import flag_overrides

        options["repair"] = args.repair
        options.update({k: v for k, v in flag_overrides(vars(args)).items() if k != "refine"})
    session = PlanSession(world, args.robot_radius, args.planner, seed=args.seed, heuristic=args.heuristic,
                          model=args.model, heuristic_scale=args.heuristic_scale, force=args.force,
                          objective=args.objective, collision=collision,
                          refine=True if args.refine else (False if args.no_refine else None), **options)
    d = world.dim
    session.scene.check_queries(queries, source=args.queries if args.queries and not is_count(args.queries) else "")
    if args.roadmap_warmup > 0:
        t = session.build_roadmap(args.roadmap_warmup, args.time_limit)
        if t > 0:
            print(f"{args.planner} roadmap: {session.planner.milestoneCount()} milestones built in {t:.2f} s "
                  "(not counted in planning times)", file=sys.stderr)
    records = []
    for q in _progress(queries, f"{args.planner} on {world.name}"):
        records.append(session.solve(q[:d], q[d:], args.time_limit))
    if args.json:
        write_json(args.json, records)
    s = plan_summary(records)
    print(f"{args.planner}: {sum(r['valid'] for r in records)}/{len(records)} valid, "
          f"median time {s['median_time_s'] * 1e3:.1f} ms, mean length {s['mean_length']:.2f} m")
    if args.plot:
        _plot_records(world, records, args.plot, session.model)
    return 0


def _add_descent_arguments(p: argparse.ArgumentParser) -> None:
    """The field planners' descent flags, one per :class:`~fbnt_ompl.descent.options.DescentOptions` field whose
    metadata names a flag (stored under :func:`~fbnt_ompl.descent.options.flag_dest`, read back by
    :func:`~fbnt_ompl.descent.options.flag_overrides`)."""
    from dataclasses import fields

    from fbnt_ompl.descent.options import DescentOptions, flag_dest

    for f in fields(DescentOptions):
        meta = f.metadata
        if "flag" not in meta:
            continue
        text = f"fbnt, ntfields, pntfields: {meta['help']}"
        if meta["flag"].startswith("--no-"):
            p.add_argument(meta["flag"], dest=flag_dest(meta["flag"]), action="store_true", help=text)
        else:
            p.add_argument(meta["flag"], dest=flag_dest(meta["flag"]), default=None, metavar=meta["metavar"],
                           help=text, type=number(f.name, allow_zero=True, at_most=meta["at_most"],
                                                     at_least=meta.get("at_least")))


def _progress(items, desc: str):
    from tqdm import tqdm

    return tqdm(items, desc=desc, unit="query", disable=len(items) < 3 or not sys.stderr.isatty(), leave=False)


def _plot_records(world, records, out, model=None) -> None:
    """Paths over the map; with a model, over its speed and T contours from the first query's goal."""
    import numpy as np

    from fbnt_ompl.core.plot import plot_field, plot_world

    paths = [np.asarray(r["path"]) for r in records]
    starts = np.array([r["start"] for r in records])
    goals = np.array([r["goal"] for r in records])
    title = f"{records[0]['planner']} on {world.name}"
    if model is not None and world.dim == 2:
        same_goal = [k for k, r in enumerate(records) if np.allclose(r["goal"], records[0]["goal"])]
        plot_field(world, model.fast, goals[0], out, paths=[paths[k] for k in same_goal],
                   starts=starts[same_goal], title=title + " (T from the goal, predicted speed)")
    else:  # a 3D map: its horizontal sections with the paths (the field's contours are drawn in 2D only)
        plot_world(world, out, paths=paths, starts=starts, goals=goals, title=title)


def cmd_validate(args) -> int:
    import numpy as np

    from fbnt_ompl.core.validate import Validator

    world = load_map_from_args(args)
    try:
        data = json.loads(Path(args.paths).read_text())
    except FileNotFoundError:
        raise InputError(f"{args.paths}: paths file not found") from None
    except IsADirectoryError:
        raise InputError(f"{args.paths}: is a folder, expected a JSON file of paths") from None
    except (json.JSONDecodeError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"{args.paths}: not valid JSON ({exc})") from None
    if isinstance(data, dict):
        data = [data]
    if not isinstance(data, list):
        raise InputError(f"{args.paths}: expected a JSON list of records with 'path' (and 'start', 'goal') or of paths")
    if not data:
        raise InputError(f"{args.paths}: no paths (expected at least one)")
    v = Validator(world, args.robot_radius)
    bad = 0
    for k, item in enumerate(data):
        if isinstance(item, dict):
            path, start, goal = item.get("path"), item.get("start"), item.get("goal")
        else:
            path, start, goal = item, None, None
        try:
            arr = np.asarray(path, float)
            start = None if start is None else np.asarray(start, float)
            goal = None if goal is None else np.asarray(goal, float)
        except (TypeError, ValueError):
            raise InputError(f"{args.paths}: path {k} is not a list of [x, y] points") from None
        for label, q in (("start", start), ("goal", goal)):
            if q is not None and (q.shape != (world.dim,) or not np.all(np.isfinite(q))):
                raise InputError(f"{args.paths}: record {k}: {label} {q.tolist()}: expected {world.dim} finite "
                                 "coordinates")
        verdict = v(arr, start, goal)
        if not verdict.valid:
            bad += 1
            print(f"path {k}: INVALID: {verdict.reason}")
        else:
            print(f"path {k}: valid, length {verdict.length:.3f} m, min clearance {verdict.min_clearance:.3f} m, "
                  f"{verdict.n_waypoints} waypoints, turning {verdict.turning:.2f} rad")
    print(f"{len(data) - bad}/{len(data)} paths valid")
    return EXIT_SOME_FAILED if bad else 0


def cmd_queries(args) -> int:
    from fbnt_ompl.core.io import check_output_file
    from fbnt_ompl.core.queries import sample_queries, save_queries

    check_output_file(args.output, "-o")
    world = load_map_from_args(args)
    q = sample_queries(world, args.robot_radius, args.n, seed=args.seed, min_separation=args.min_separation)
    save_queries(args.output, q)
    print(f"wrote {len(q)} queries to {args.output}")
    return 0


MODELS_DIR = data_dir("models")
"""Shipped checkpoints (``<map>.pt``, each made by ``fbnt-ompl train``; :func:`fbnt_ompl.core.shipped.data_dir`)."""


def _bench(world, args, specs, queries, collision=None) -> int:
    from fbnt_ompl.bench.suite import run_suite
    from fbnt_ompl.core.io import check_output_dir

    check_output_dir(args.out, "--out")
    result = run_suite(world, args.robot_radius, specs, queries, args.time_limit, args.out, seed=args.seed,
                       model_path=args.model, force=getattr(args, "force", False),
                       progress=sys.stderr.isatty(), heuristic_scale=getattr(args, "heuristic_scale", 1.0),
                       collision=collision)
    print(Path(result["files"]["summary_md"]).read_text())
    for what in ("db", "map_db", "summary_json", "query_plot", "time", "length"):
        if what in result["files"]:
            print(f"wrote {result['files'][what]}")
    return 0


def cmd_bench(args) -> int:
    from fbnt_ompl.bench.suite import parse_specs

    specs = parse_specs(args.planners, args.objective, refine=True if args.refine else None)
    world = load_map_from_args(args)
    from fbnt_ompl.core.collision import CollisionModel

    collision = CollisionModel(world, args.robot_radius)  # one FCL model for the queries and the scene
    return _bench(world, args, specs, _queries_from_args(args, world, collision), collision)




def cmd_demo(args) -> int:
    from fbnt_ompl.bench.suite import parse_specs
    from fbnt_ompl.core.io import check_output_dir
    from fbnt_ompl.core.maps import load_map
    from fbnt_ompl.core.queries import sample_queries
    from fbnt_ompl.ompl.registry import DEMO_PLANNERS

    check_output_dir(args.out, "--out")
    world = load_map(args.map)
    if args.model is None:
        args.model = str(MODELS_DIR / f"{world.name}.pt")
    specs = parse_specs(DEMO_PLANNERS)
    if not Path(args.model).exists():
        raise InputError(f"{args.model}: no trained model; make one with "
                         f"'fbnt-ompl train {world.name} -o {args.model}'")
    from fbnt_ompl.core.collision import CollisionModel

    collision = CollisionModel(world, args.robot_radius)  # one FCL model for the queries and the scene
    queries = sample_queries(world, args.robot_radius, args.queries, seed=args.seed, collision=collision)
    return _bench(world, args, specs, queries, collision)


def cmd_sweep(args) -> int:
    from fbnt_ompl.sweep.run import print_plan, run_sweep
    from fbnt_ompl.sweep.spec import load_spec

    spec = load_spec(args.spec, out=args.out)
    only = {m.strip() for m in args.maps.split(",") if m.strip()} if args.maps else None
    if args.dry_run:
        print_plan(spec, only=only)
        return 0
    tty = sys.stderr.isatty()
    report = run_sweep(spec, address=args.address, jobs=args.jobs, retries=args.retries, progress=tty,
                       echo=None if tty else (lambda line: print(line, file=sys.stderr, flush=True)), only=only)
    print("\n".join(report.lines()))
    return EXIT_SOME_FAILED if report.failed else 0


def _parent_parsers() -> dict[str, argparse.ArgumentParser]:
    """The option groups several commands share, as argparse parents: ``map`` (MAP and how it is read),
    ``robot``, ``seed``, ``time``, ``model`` (checkpoint and --force), ``optimising`` (heuristic scale, objective)."""
    def parent() -> argparse.ArgumentParser:
        return argparse.ArgumentParser(add_help=False)

    out = {k: parent() for k in ("map", "robot", "seed", "time", "model", "optimising")}
    add_map_arguments(out["map"])
    add_settings_arguments(out["robot"], "robot_radius")
    add_settings_arguments(out["seed"], "seed")
    add_settings_arguments(out["time"], "time_limit")
    out["model"].add_argument("--model", nargs="+", default=None, metavar="MODEL.pt",
                              help="checkpoints from 'fbnt-ompl train' for fbnt, ntfields, pntfields and the +fbnt "
                                   "heuristic (one per method; each planner takes the one trained with its method)")
    out["model"].add_argument("--force", action="store_true", help="use a model trained for another map or robot radius")
    add_settings_arguments(out["optimising"], "heuristic_scale", "objective")
    return out


def _setting_types() -> dict[str, dict]:
    """How the flag of each :class:`~fbnt_ompl.bench.settings.BenchSettings` field reads its text."""
    from fbnt_ompl.ompl.registry import OBJECTIVES

    return {"queries": {"type": count("number of queries")}, "seed": {"type": seed},
            "time_limit": {"type": time_limit}, "robot_radius": {"type": robot_radius},
            "objective": {"choices": OBJECTIVES}, "heuristic_scale": {"type": heuristic_scale},
            "roadmap_warmup": {"type": count("roadmap warm-up", 0, 1000)}}


def add_settings_arguments(parser: argparse.ArgumentParser, *names: str, **defaults) -> None:
    """The flags of the benchmark settings ``names`` (fields of :class:`~fbnt_ompl.bench.settings.BenchSettings`,
    declared there once): ``--`` and the name with dashes, the declared default (or the one ``defaults`` gives),
    the declared help naming it, and the types of :mod:`fbnt_ompl.cli.args`. ``bench`` and the commands sharing
    its options take theirs from here, and so do the benchmark scripts (``benchmarks/*.py``)."""
    from fbnt_ompl.bench.settings import BenchSettings

    types = _setting_types()
    for name in names:
        default = defaults.get(name, BenchSettings.default(name))
        parser.add_argument("--" + name.replace("_", "-"), default=default, help=BenchSettings.help(name, default),
                            **types.get(name, {}))


def build_parser() -> argparse.ArgumentParser:
    from fbnt_ompl.ompl.planners import PLANNERS  # loads torch and OMPL here, where main() holds Ctrl-C back
    from fbnt_ompl.ompl.registry import HEURISTICS

    parser = _Parser(prog="fbnt-ompl", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging (-vv: debug)")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sub.add_parser("maps", help="list the shipped maps").set_defaults(func=cmd_maps)

    par = _parent_parsers()
    p = sub.add_parser("show", help="render a map to an image", parents=[par["map"]])
    p.add_argument("-o", "--output", required=True,
                   help="figure file to write (format from the suffix: .png, .pdf, .svg, ...; PNG without one)")
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("plan", help="plan queries with one planner and validate every path",
                       parents=[par["map"], par["robot"], par["seed"], par["time"], par["model"], par["optimising"]])
    p.add_argument("--planner", required=True, choices=PLANNERS)
    p.add_argument("--start", type=float, nargs="+", metavar="X", help="start point in metres")
    p.add_argument("--goal", type=float, nargs="+", metavar="X", help="goal point in metres")
    p.add_argument("--queries", type=queries_or_count, help="a JSON/.scen file of queries, or a number N of seeded random ones")
    p.add_argument("--json", help="write the records here")
    p.add_argument("--plot", help="draw the paths over the map into this figure (.png, .pdf, .svg, ...)")
    p.add_argument("--roadmap-warmup", type=count("roadmap warm-up", 0, 1000), default=5,
                   help="warm-up queries that grow a LazyPRM/PRM roadmap before timing (default 5)")
    p.add_argument("--fmm-speed", choices=("tsdf", "unit"), default="tsdf",
                   help="fmm, gridastar: speed model, tsdf (travel time under the TSDF speed, default) or unit (length)")
    p.add_argument("--refine", action="store_true",
                   help="refine each path under the travel-time objective (shortcuts, then an elastic band on the TSDF "
                        "speed), inside the planner's time; the field planners do so by default")
    p.add_argument("--heuristic", choices=HEURISTICS, default="euclidean",
                   help="how bitstar/aitstar/eitstar/lazyprmstar/rrtstar use the field: euclidean (the Euclidean "
                        "bound alone, default), fbnt (the learned T as heuristic), fbnt-estimate (T as EIT*'s best "
                        "estimate), fbnt-seed (the fbnt planner's path as the first samples)")
    p.add_argument("--repair", action="store_true", help="fbnt, ntfields, pntfields: replan invalid stretches with RRTConnect")
    _add_descent_arguments(p)
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("validate", help="validate paths (exit 0: all valid, 1: some invalid, 2: bad input)",
                       parents=[par["map"], par["robot"]])
    p.add_argument("paths", help="JSON: records of 'fbnt-ompl plan --json' or a list of paths")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("queries", help="sample seeded start/goal queries into a JSON file",
                       parents=[par["map"], par["robot"], par["seed"]])
    p.add_argument("-n", type=count("number of queries"), default=50, help="queries (default 50)")
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--min-separation", type=number("min separation", allow_zero=True), default=None, help="metres (default a tenth of the diagonal)")
    p.set_defaults(func=cmd_queries)

    from fbnt_ompl.bench.settings import BenchSettings

    p = sub.add_parser("bench", help="benchmark planners through ompl.tools.Benchmark (logs, database, summary, plots)",
                       parents=[par["map"], par["robot"], par["seed"], par["time"], par["model"], par["optimising"]])
    add_settings_arguments(p, "planners")
    p.add_argument("--refine", action="store_true",
                   help="refine every planner's paths (as NAME+refine for each planner without +refine / +raw)")
    p.add_argument("--queries", type=queries_or_count, default=str(BenchSettings.default("queries")),
                   help="a number N of seeded queries, or a JSON/.scen file")
    p.add_argument("--start", type=float, nargs="+", metavar="X", help=argparse.SUPPRESS)
    p.add_argument("--goal", type=float, nargs="+", metavar="X", help=argparse.SUPPRESS)
    p.add_argument("--out", default="bench_out", help="output folder (default ./bench_out)")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("demo", help="the main job: fbnt, rrtconnect, lazyprm, fmm and gridastar, raw and refined, "
                                    "on the small house",
                       parents=[par["robot"], par["seed"], par["time"]])
    p.add_argument("--map", default="small_house")
    p.add_argument("--model", default=None, help="checkpoint (default: the shipped one of the map)")
    p.add_argument("--queries", type=count("number of queries"), default=50)
    p.add_argument("--out", default="demo_out", help="output folder (default ./demo_out)")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("sweep", help="run a sweep spec (trainings and sharded benchmarks) as Ray tasks, resumable")
    p.add_argument("spec", metavar="SPEC.yaml", help="the sweep: a 'train' and/or a 'bench' stage (see sweeps/)")
    p.add_argument("--address", default=None,
                   help="a Ray cluster to run on (default $RAY_ADDRESS, else a local Ray on this machine)")
    p.add_argument("--jobs", type=count("jobs", 1, 4096), default=None,
                   help="tasks at a time on local Ray (default: one per core)")
    p.add_argument("--out", default=None, help="the sweep's folder (default: the spec's 'out')")
    p.add_argument("--retries", type=count("retries", 0, 100), default=2,
                   help="resubmissions of a task whose worker died (default 2)")
    p.add_argument("--maps", default=None, metavar="A,B", help="run the tasks of these maps of the spec only")
    p.add_argument("--dry-run", action="store_true", help="list the tasks and which are finished; run nothing")
    p.set_defaults(func=cmd_sweep)

    from fbnt_ompl.cli.train import add_diagnose_arguments, add_train_arguments, run_diagnose, run_train

    p = sub.add_parser("train", help="train a field for a map (FB-NTFields; --method ntfields|pntfields for the baselines)")
    add_train_arguments(p)
    p.set_defaults(func=run_train)
    p = sub.add_parser("diagnose", help="why the field's descents fail: failure kinds and a figure per failed query")
    add_diagnose_arguments(p)
    p.set_defaults(func=run_diagnose)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run one sub-command; returns the exit code (see the module docstring)."""
    args = None
    try:
        with ctrl_c_deferred():  # the parser imports the planners, and with them torch and OMPL
            parser = build_parser()
        args = parser.parse_args(argv)
        logging.basicConfig(level=[logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)],
                            format="%(levelname)s %(name)s: %(message)s")
        from fbnt_ompl.ompl import set_log_level

        set_log_level(["error", "info", "debug"][min(args.verbose, 2)])
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"fbnt-ompl: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except WorkerFailed as exc:
        print(f"fbnt-ompl: error: {exc}", file=sys.stderr)
        return EXIT_SOME_FAILED
    except KeyboardInterrupt:
        print("fbnt-ompl: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader of stdout went away (``fbnt-ompl maps | head``): nothing more to say
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error when Python flushes
        return 0
    except MemoryError:
        print("fbnt-ompl: error: out of memory (a count or map too large for this machine?)", file=sys.stderr)
        return EXIT_INPUT
    except Exception as exc:  # an internal error: one line unless --debug
        if args is not None and args.debug:
            raise
        print(f"fbnt-ompl: internal error: {type(exc).__name__}: {exc} (rerun with --debug for the traceback)",
              file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
