"""Median planning time, success rate and mean length of RRTConnect, LazyPRM and FMM on seeded queries.

    python benchmarks/baselines.py --maps small_house willow_garage --queries 50

Success = the validator accepts the path. LazyPRM's roadmap warm-up is timed separately.
"""

from __future__ import annotations

import argparse

from fbnt_ompl.bench.machine import machine_line
from fbnt_ompl.bench.tables import md_head, md_row
from fbnt_ompl.cli.commands import add_settings_arguments
from fbnt_ompl.core.maps import load_map
from fbnt_ompl.core.queries import sample_queries
from fbnt_ompl.ompl import set_log_level
from fbnt_ompl.ompl.registry import BASELINE_PLANNERS, PLANNERS
from fbnt_ompl.ompl.session import PlanSession, plan_summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", nargs="+", default=["small_house", "willow_garage"])
    ap.add_argument("--planners", nargs="+", default=list(BASELINE_PLANNERS), choices=PLANNERS)
    add_settings_arguments(ap, "queries", "robot_radius", "time_limit", "seed")
    args = ap.parse_args()
    set_log_level("error")
    print(machine_line())
    print(f"{args.queries} seeded queries (seed {args.seed}), robot radius {args.robot_radius} m, "
          f"time limit {args.time_limit} s")
    print(md_head(["map", "planner", "success", "median time [ms]", "mean length [m]", "roadmap build [s]"]))
    for name in args.maps:
        world = load_map(name)
        d = world.dim
        queries = sample_queries(world, args.robot_radius, args.queries, seed=args.seed)
        for planner in args.planners:
            session = PlanSession(world, args.robot_radius, planner, seed=args.seed)
            session.build_roadmap()
            s = plan_summary([session.solve(q[:d], q[d:], args.time_limit) for q in queries])
            print(md_row([name, planner, f"{s['success']:.0%}", f"{s['median_time_s'] * 1e3:.1f}",
                          f"{s['mean_length']:.2f}", f"{session.roadmap_time_s:.2f}"]), flush=True)


if __name__ == "__main__":
    main()
