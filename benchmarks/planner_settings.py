"""How many seeded queries OMPL's optimising planners solve within a time limit, with the catalogue's settings or
others: the measurement behind :data:`fbnt_ompl.ompl.registry.PLANNER_SETTINGS`.

    python benchmarks/planner_settings.py                                   # Willow Garage, 20 queries, 5 s
    python benchmarks/planner_settings.py --objective time --planners aitstar bitstar
    python benchmarks/planner_settings.py --planners aitstar --set aitstar:samples_per_batch=100   # OMPL's default

Each planner solves every query once through :class:`~fbnt_ompl.ompl.session.PlanSession` (as ``fbnt-ompl plan``
does: the Euclidean heuristic, OMPL reseeded per query and planner); a query counts as solved when the planner
returns an exact solution within the limit and the validator accepts its path. Each planner is a task on a local
Ray (``--jobs`` at a time, one core each) that writes ``OUT/PLANNER.json`` atomically; a rerun prints what exists.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from pathlib import Path

import numpy as np

from fbnt_ompl.bench.machine import machine_line
from fbnt_ompl.bench.tables import add_results_arguments, md_head, md_row, report_failures
from fbnt_ompl.cli.commands import add_settings_arguments
from fbnt_ompl.ompl.registry import OPTIMISING

PLANNERS = OPTIMISING
"""The planners measured by default: every optimising one."""
RESULTS = Path(__file__).resolve().parent / "results" / "planner_settings"


def parse_sets(items: list[str]) -> dict[str, dict[str, str]]:
    """``["aitstar:samples_per_batch=100"]`` -> ``{"aitstar": {"samples_per_batch": "100"}}``."""
    out: dict[str, dict[str, str]] = {}
    for item in items:
        planner, _, kv = item.partition(":")
        key, sep, value = kv.partition("=")
        if not (planner and key and sep):
            raise SystemExit(f"--set {item!r}: expected PLANNER:NAME=VALUE")
        out.setdefault(planner, {})[key] = value
    return out


def run_planner(args: argparse.Namespace, planner: str) -> dict:
    """Solve the seeded queries with ``planner``; ``{"planner", "settings", "solved", "queries", "costs"}``."""
    from fbnt_ompl.core.maps import load_map
    from fbnt_ompl.core.queries import sample_queries
    from fbnt_ompl.ompl import set_log_level
    from fbnt_ompl.ompl.planners.base import ompl_settings
    from fbnt_ompl.ompl.session import PlanSession, reseed_ompl

    set_log_level("error")
    world = load_map(args.map)
    queries = sample_queries(world, args.robot_radius, args.queries, seed=args.seed)
    session = PlanSession(world, args.robot_radius, planner, seed=args.seed, objective=args.objective)
    for key, value in parse_sets(args.set).get(planner, {}).items():
        if not session.planner.inner.params().setParam(key, value):
            raise SystemExit(f"--set {planner}:{key}={value}: {planner} has no such parameter")
    d = world.dim
    solved, lengths = 0, []
    for i, q in enumerate(queries):
        reseed_ompl(args.seed, i, planner)
        rec = session.solve_record(q[:d], q[d:], args.time_limit)
        solved += rec.success
        if rec.success:
            lengths.append(rec.path_len)
    return {"planner": planner, "settings": ompl_settings(session.planner.inner), "solved": solved,
            "queries": len(queries), "median_length_m": float(np.median(lengths)) if lengths else None}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default="willow_garage")
    ap.add_argument("--planners", nargs="+", default=list(PLANNERS))
    add_settings_arguments(ap, "objective", "queries", "time_limit", "robot_radius", "seed", queries=20,
                           time_limit=5.0)
    ap.add_argument("--set", nargs="*", default=[], metavar="PLANNER:NAME=VALUE",
                    help="a declared parameter instead of the catalogue's (give another --out)")
    add_results_arguments(ap, "results/planner_settings/MAP_OBJECTIVE", "planners", table_only=False)
    args = ap.parse_args(argv)
    parse_sets(args.set)  # refuse a malformed --set before any work
    out = Path(args.out or RESULTS / f"{args.map}_{args.objective}").resolve()
    out.mkdir(parents=True, exist_ok=True)
    todo = [p for p in args.planners if args.force or not (out / f"{p}.json").exists()]
    if todo:
        from fbnt_ompl.sweep.run import run_jobs

        report_failures(run_jobs(functools.partial(_job, args, out), todo, args.jobs), todo)
    print(f"map {args.map}, objective {args.objective}, {args.queries} seeded queries (seed {args.seed}), "
          f"time limit {args.time_limit} s, robot radius {args.robot_radius} m\n")
    print(md_head(["planner", "solved (exact, validated)", "median length [m]", "settings"]))
    for planner in args.planners:
        f = out / f"{planner}.json"
        if not f.exists():
            print(f"| {planner} | not run | | |")
            continue
        r = json.loads(f.read_text())
        length = "-" if r["median_length_m"] is None else f"{r['median_length_m']:.2f}"
        settings = ", ".join(f"{key}={v}" for key, v in sorted(r["settings"].items()))
        print(md_row([planner, f"{r['solved']}/{r['queries']}", length, settings]))
    print(f"\n{machine_line()}")
    return 0


def _job(args: argparse.Namespace, out: Path, planner: str) -> int:
    from fbnt_ompl.core.io import write_json

    write_json(out / f"{planner}.json", run_planner(args, planner))
    return 0


if __name__ == "__main__":
    sys.exit(main())
