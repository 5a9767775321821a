"""Planning time of the FBNT planner through OMPL (SimpleSetup.solve), with every path validated.

    python benchmarks/fbnt_planner.py --map small_house --model models/small_house.pt --queries 100
    python benchmarks/fbnt_planner.py --map willow_garage --model models/willow_garage.pt --queries 100
    python benchmarks/fbnt_planner.py --map small_house --model models/small_house.pt --no-refine

Prints the machine, the median/mean/p90 planning time, the success rate (exact AND validator-valid),
how the solved queries were solved (direct descent, one-sided fallback, boundary following, subgoal chain) and how
many paths the refinement replaced (``--no-refine``: the descent's paths as found),
descent steps and the cost split: descent (field evaluation) versus OMPL motion checks. The subgoal graph
is ready before the first query (OMPL's setup), read from the checkpoint or built, and not counted.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from fbnt_ompl.bench.machine import machine_line
from fbnt_ompl.cli.commands import add_settings_arguments
from fbnt_ompl.core.maps import load_map
from fbnt_ompl.core.queries import sample_queries
from fbnt_ompl.descent.subgoals import descend_or_chain
from fbnt_ompl.ompl import set_log_level
from fbnt_ompl.ompl.session import PlanSession


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default="small_house")
    ap.add_argument("--model", required=True)
    add_settings_arguments(ap, "queries", "robot_radius", "time_limit", "seed", queries=100)
    ap.add_argument("--repair", action="store_true")
    ap.add_argument("--no-refine", action="store_true", help="return the descent's paths unrefined")
    args = ap.parse_args()
    set_log_level("error")
    world = load_map(args.map)
    queries = sample_queries(world, args.robot_radius, args.queries, seed=args.seed)
    session = PlanSession(world, args.robot_radius, "fbnt", seed=args.seed, model=args.model, repair=args.repair,
                          refine=not args.no_refine)
    planner = session.planner
    d = world.dim
    t0 = time.perf_counter()
    planner._ensure_graph()  # setup: the subgoal graph (from the checkpoint, or built here)
    graph_s = time.perf_counter() - t0
    session.solve(queries[0, :d], queries[0, d:], args.time_limit)  # warm caches (not counted)
    recs, steps, modes, refined = [], [], [], 0
    for q in queries:
        recs.append(session.solve(q[:d], q[d:], args.time_limit))
        steps.append(planner.last_stats.get("descent_steps", 0))
        modes.append(planner.last_stats.get("descent_mode", 0))
        refined += planner.last_stats.get("refined", 0)
    times = np.array([r["time_s"] for r in recs])
    ok = np.array([r["valid"] and r["status"] == "exact" for r in recs])
    t0 = time.perf_counter()
    for q in queries:
        descend_or_chain(planner.fast, world, args.robot_radius, planner.guard,
                         planner.graph if planner.subgoals else None, q[None, :d], q[None, d:], planner.options)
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
    print(f"descent: guard {planner.guard.margin if planner.guard else None} m, fallback {planner.fallback}, "
          f"follow {planner.follow}, subgoals {planner.subgoals}, refine {planner.refine} ({refined} paths refined)"
          + (f" (graph {len(planner.graph.nodes)} nodes, {len(planner.graph.edges)} edges, ready in {graph_s:.2f} s)"
             if planner.graph is not None else ""))
    names = ("direct", "start only", "goal only", "after following", "subgoal chain")
    counts = np.bincount(np.array(modes, int)[ok], minlength=5)
    print("solved by: " + ", ".join(f"{n} {c}" for n, c in zip(names, counts)))
    print(f"descent steps: median {int(np.median(steps))}, max {int(np.max(steps))}; "
          f"descent alone {descent * 1e3:.1f} ms/query (mean), so refinement, OMPL checks and bookkeeping ~"
          f"{(times.mean() - descent) * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
