"""The first descent's patience before the subgoal chains (:data:`~fbnt_ompl.descent.subgoals.FIRST_PATIENCE`), paired
per query on the development suite.

    python benchmarks/first_patience.py                       # every suite map, 100 queries, patience 100 50 30
    python benchmarks/first_patience.py --maps willow_garage --patience 100 50 --queries 50

Per map: one fbnt planner (shipped checkpoint, default settings) set up once; each seeded query is solved with every
patience in turn (the module constant set before each solve), so the machine's noise meets them alike. Printed per
map and patience: validated success, median and p90 planning time, the median's ratio to the first patience's, and
the paths' travel time against FMM's path on the same queries (median, p90) with their clearance ratio.
"""

from __future__ import annotations

import argparse
import sys

from field_suite import SUITE  # the development suite, declared once (benchmarks/field_suite.py)
from query_speed import solve_summary  # the planning-time summary of PlanSession records, declared once

from fbnt_ompl.bench.machine import machine_line
from fbnt_ompl.bench.tables import md_head, md_row
from fbnt_ompl.cli.commands import add_settings_arguments
from fbnt_ompl.core.errors import InputError


def run_map(args, map_name: str) -> list[tuple]:
    """The rows of one map: (map, patience, success, median ms, p90 ms, ratio, travel median, p90, clearance)."""
    from fbnt_ompl.core.maps import load_map
    from fbnt_ompl.core.queries import sample_queries
    from fbnt_ompl.descent import subgoals
    from fbnt_ompl.evaluate.quality import Reference, path_quality
    from fbnt_ompl.field.config import SpeedConfig
    from fbnt_ompl.ompl import set_log_level
    from fbnt_ompl.ompl.session import PlanSession

    set_log_level("error")
    world = load_map(map_name)
    d = world.dim
    queries = sample_queries(world, args.robot_radius, args.queries, seed=args.seed)
    session = PlanSession(world, args.robot_radius, "fbnt", seed=args.seed, model=map_name)
    saved = subgoals.FIRST_PATIENCE
    records = {p: [] for p in args.patience}
    try:
        session.solve(queries[0, :d], queries[0, d:], args.time_limit)  # set-up and warm-up
        for q in queries:
            for p in args.patience:
                subgoals.FIRST_PATIENCE = p
                records[p].append(session.solve(q[:d], q[d:], args.time_limit))
    finally:
        subgoals.FIRST_PATIENCE = saved
    ref = Reference.build(world, args.robot_radius, SpeedConfig(), queries)
    rows, first = [], None
    for p, recs in records.items():
        row, ok = solve_summary(recs)
        q = path_quality(world, args.robot_radius, SpeedConfig(), [r["path"] for r in recs], ok, ref)
        med = row["median_ms"]
        first = first or med
        rows.append((map_name, p, f"{row['success']:.1%}", f"{med:.2f}", f"{row['p90_ms']:.2f}",
                     f"{med / first:.2f}x", f"{q['time_ratio']['median']:.4f}", f"{q['time_ratio']['p90']:.4f}",
                     f"{q['clearance']['ratio']:.3f}"))
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", nargs="+", default=list(SUITE), help="maps (default: the development suite)")
    ap.add_argument("--patience", nargs="+", type=int, default=[100, 50, 30],
                    help="first-descent patiences to compare (steps; the first is the ratios' reference)")
    add_settings_arguments(ap, "queries", "robot_radius", "time_limit", "seed", queries=100)
    args = ap.parse_args()
    try:
        if any(p < 1 for p in args.patience):
            raise InputError(f"--patience {args.patience}: expected steps of at least 1")
        rows = [row for m in args.maps for row in run_map(args, m)]
    except InputError as exc:
        print(f"first_patience: error: {exc}", file=sys.stderr)
        return 2
    print(md_head(("map", "first patience", "success", "median [ms]", "p90 [ms]", "median / the first's",
                   "travel time / FMM path median", "p90", "clearance / FMM path's")))
    for row in rows:
        print(md_row(row))
    print(f"\n{' '.join(['python', 'benchmarks/first_patience.py', *sys.argv[1:]])}; {machine_line()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
