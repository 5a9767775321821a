"""What the learned cost-to-go buys AIT*, EIT* and LazyPRM*: time to first solution and path cost over time.

BIT* is left out: with the learned heuristic it segfaults in ompl 1.7.0 (see fbnt_ompl.planning).

    python benchmarks/heuristic.py --map willow_garage --model models/willow_garage.pt --queries 30
    python benchmarks/heuristic.py --map auburn --model models/auburn.pt --queries 30
    python benchmarks/heuristic.py --map small_house --model models/small_house.pt --quick

Each planner runs every query once for the largest budget; a termination-condition callback records
when the first exact solution appeared and the best path length at each budget (1, 2, 5 s). Path
lengths at a budget count only if the validator accepts the final path of that run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from machine import machine_line  # noqa: E402

from fbnt_ompl._ompl import ob, set_log_level  # noqa: E402
from fbnt_ompl.maps import load_map  # noqa: E402
from fbnt_ompl.ompl_setup import path_to_array, to_state  # noqa: E402
from fbnt_ompl.planning import PlanSession  # noqa: E402
from fbnt_ompl.queries import sample_queries  # noqa: E402


def run_one(session: PlanSession, start, goal, budgets) -> dict:
    """Solve one query for ``max(budgets)`` seconds, sampling the best solution length over time."""
    ss, planner = session.ss, session.planner
    ss.clear()
    ss.setStartAndGoalStates(to_state(ss.getStateSpace(), start), to_state(ss.getStateSpace(), goal))
    ss.setup()
    marks = {b: None for b in budgets}
    first = [None]
    t0 = time.perf_counter()
    horizon = max(budgets)

    def best_length():
        pdef = planner.inner.getProblemDefinition() if hasattr(planner, "inner") else ss.getProblemDefinition()
        if pdef is None or not pdef.hasExactSolution():
            return None
        return pdef.getSolutionPath().length()

    def stop() -> bool:
        t = time.perf_counter() - t0
        length = best_length()
        if length is not None and first[0] is None:
            first[0] = t
        for b in budgets:
            if t <= b:
                marks[b] = length
        return t >= horizon

    status = planner.solve(ob.PlannerTerminationCondition(ob.PlannerTerminationConditionFn(stop)))
    final = ss.getProblemDefinition()
    valid = False
    if final.hasExactSolution():
        path = path_to_array(final.getSolutionPath(), len(start))
        valid = session.validator(path, start, goal).valid
    return {"first": first[0], "marks": marks, "valid": valid, "status": str(status)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--map", default="willow_garage")
    ap.add_argument("--model", required=True)
    ap.add_argument("--planners", nargs="+", default=["aitstar", "eitstar", "lazyprmstar"])
    ap.add_argument("--queries", type=int, default=30)
    ap.add_argument("--budgets", type=float, nargs="+", default=[1.0, 2.0, 5.0])
    ap.add_argument("--robot-radius", type=float, default=0.2)
    ap.add_argument("--scale", type=float, default=1.0, help="factor on the learned heuristic")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="5 queries, budgets 0.5 1 2 s")
    args = ap.parse_args()
    if args.quick:
        args.queries, args.budgets = 5, [0.5, 1.0, 2.0]
    set_log_level("error")
    world = load_map(args.map)
    queries = sample_queries(world, args.robot_radius, args.queries, seed=args.seed)
    print(machine_line())
    print(f"map {world.name}, {len(queries)} seeded queries (seed {args.seed}), robot radius {args.robot_radius} m, "
          f"heuristic scale {args.scale}, model {args.model}")
    head = " | ".join(f"length @{b:g}s [m] (solved)" for b in args.budgets)
    print(f"| planner | heuristic | first solution median [s] | {head} | final path valid |")
    print("|---|---|---|" + "---|" * len(args.budgets) + "---|")
    for name in args.planners:
        for heuristic in ("euclidean", "fbnt"):
            session = PlanSession(world, args.robot_radius, name, seed=args.seed, heuristic=heuristic,
                                  model=args.model, heuristic_scale=args.scale)
            rows = [run_one(session, q[:2], q[2:], args.budgets) for q in queries]
            firsts = [r["first"] for r in rows if r["first"] is not None]
            cells = []
            for b in args.budgets:
                vals = [r["marks"][b] for r in rows if r["marks"][b] is not None and r["valid"]]
                cells.append(f"{np.mean(vals):.2f} ({len(vals)}/{len(rows)})" if vals else f"- (0/{len(rows)})")
            med = f"{np.median(firsts):.3f}" if firsts else "-"
            print(f"| {name} | {heuristic} | {med} ({len(firsts)}/{len(rows)}) | " + " | ".join(cells)
                  + f" | {sum(r['valid'] for r in rows)}/{len(rows)} |", flush=True)


if __name__ == "__main__":
    main()
