"""Median planning time, success rate and mean length of RRTConnect, LazyPRM and FMM on seeded queries.

    python benchmarks/baselines.py --maps small_house willow_garage --queries 50

Success = the validator accepts the path. LazyPRM's roadmap warm-up is timed separately.
"""

from __future__ import annotations

import argparse

from fbnt_ompl.bench.machine import machine_line
from fbnt_ompl.ompl import set_log_level
from fbnt_ompl.core.maps import load_map
from fbnt_ompl.ompl.session import PlanSession, plan_summary
from fbnt_ompl.core.queries import sample_queries


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--maps", nargs="+", default=["small_house", "willow_garage"])
    ap.add_argument("--planners", nargs="+", default=["rrtconnect", "lazyprm", "fmm"])
    ap.add_argument("--queries", type=int, default=50)
    ap.add_argument("--robot-radius", type=float, default=0.2)
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    set_log_level("error")
    print(machine_line())
    print(f"{args.queries} seeded queries (seed {args.seed}), robot radius {args.robot_radius} m, "
          f"time limit {args.time_limit} s")
    print("| map | planner | success | median time [ms] | mean length [m] | roadmap build [s] |")
    print("|---|---|---|---|---|---|")
    for name in args.maps:
        world = load_map(name)
        queries = sample_queries(world, args.robot_radius, args.queries, seed=args.seed)
        for planner in args.planners:
            session = PlanSession(world, args.robot_radius, planner, seed=args.seed)
            session.build_roadmap()
            recs = [session.solve(q[:2], q[2:], args.time_limit) for q in queries]
            s = plan_summary(recs)
            print(f"| {name} | {planner} | {s['success']:.0%} | {s['median_time_s'] * 1e3:.1f} | "
                  f"{s['mean_length']:.2f} | {session.roadmap_time_s:.2f} |", flush=True)


if __name__ == "__main__":
    main()
