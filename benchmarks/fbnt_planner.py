"""Planning time of the FBNT planner through OMPL (SimpleSetup.solve), with every path validated.

    python benchmarks/fbnt_planner.py --map small_house --model models/small_house.pt --queries 100
    python benchmarks/fbnt_planner.py --map willow_garage --model models/willow_garage.pt --queries 100

Prints the machine, the median/mean/p90 planning time, the success rate (exact AND validator-valid),
descent steps and the cost split: descent (field evaluation) versus OMPL motion checks.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import machine_line  # noqa: E402

from fbnt_ompl._ompl import set_log_level  # noqa: E402
from fbnt_ompl.field.descent import extract_paths  # noqa: E402
from fbnt_ompl.maps import load_map  # noqa: E402
from fbnt_ompl.planning import PlanSession  # noqa: E402
from fbnt_ompl.queries import sample_queries  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--map", default="small_house")
    ap.add_argument("--model", required=True)
    ap.add_argument("--queries", type=int, default=100)
    ap.add_argument("--robot-radius", type=float, default=0.2)
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repair", action="store_true")
    args = ap.parse_args()
    set_log_level("error")
    world = load_map(args.map)
    queries = sample_queries(world, args.robot_radius, args.queries, seed=args.seed)
    session = PlanSession(world, args.robot_radius, "fbnt", seed=args.seed, model=args.model, repair=args.repair)
    planner = session.planner
    d = world.dim
    session.solve(queries[0, :d], queries[0, d:], args.time_limit)  # warm caches (not counted)
    recs, steps = [], []
    for q in queries:
        recs.append(session.solve(q[:d], q[d:], args.time_limit))
        steps.append(planner.last_stats.get("descent_steps", 0))
    times = np.array([r["time_s"] for r in recs])
    ok = np.array([r["valid"] and r["status"] == "exact" for r in recs])
    t0 = time.perf_counter()
    for q in queries:
        extract_paths(planner.fast, q[None, :d], q[None, d:], step=planner.step, tol=planner.tolerance,
                      max_steps=planner.max_steps, guard=planner.guard, fallback=planner.fallback)
    descent = (time.perf_counter() - t0) / len(queries)
    print(machine_line())
    print(f"map {world.name}, model {args.model} ({planner.model.n_params()} parameters), {len(queries)} seeded "
          f"queries (seed {args.seed}), robot radius {args.robot_radius} m, repair {args.repair}")
    print(f"success (exact and valid): {ok.mean():.1%}")
    print(f"planning time: median {np.median(times) * 1e3:.1f} ms, mean {times.mean() * 1e3:.1f} ms, "
          f"p90 {np.percentile(times, 90) * 1e3:.1f} ms")
    if ok.any():
        print(f"planning time of the solved queries: median {np.median(times[ok]) * 1e3:.1f} ms, "
              f"mean {times[ok].mean() * 1e3:.1f} ms")
    print(f"descent: guard {planner.guard.margin if planner.guard else None} m, fallback {planner.fallback}")
    print(f"descent steps: median {int(np.median(steps))}, max {int(np.max(steps))}; "
          f"descent alone {descent * 1e3:.1f} ms/query (mean), so OMPL checks and bookkeeping ~"
          f"{(times.mean() - descent) * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
