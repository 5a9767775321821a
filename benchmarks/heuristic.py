"""What the learned field buys OMPL's optimising planners: BIT*, AIT*, EIT*, LazyPRM*, RRT* x the ways to use it
(``--heuristic`` of ``plan``: the Euclidean bound, the learned T as heuristic, T as EIT*'s best estimate, the fbnt
planner's path as the first samples) on the travel-time objective (or on path length), against the optimum of the
same objective.

    python benchmarks/heuristic.py --objective time --queries 30            # house, depot, Willow Garage
    python benchmarks/heuristic.py --objective length --queries 10 --scale auto
    python benchmarks/heuristic.py --maps willow_garage atkinson_1f --planners bitstar aitstar eitstar rrtstar \
        --heuristics euclidean fbnt-estimate fbnt-seed --out benchmarks/results/heuristic/ways_time
    python benchmarks/heuristic.py --objective time --table-only            # print the table of what exists

``fbnt-estimate`` runs for EIT* only (no other planner reads ``motionCostBestEstimate``).

Each (map, planner, heuristic) is a task on a local Ray (:func:`fbnt_ompl.sweep.run.run_jobs`: ``--jobs`` at a time,
one torch thread each) and writes
``OUT/MAP__PLANNER__HEURISTIC.json`` atomically, so a rerun resumes. Every query runs once for the largest
budget; the termination condition's callback samples the planner's own "best cost" progress property (the
same for all four planners, LazyPRM* included) to give the time of the first solution, the cost at each
budget and the time to reach within 5 % of the optimum. The optimum of each query is the smaller of fast
marching on the planning grid at the objective's speed (unit for length, the field's TSDF speed for time,
the cells where the robot does not fit masked) and the best validated cost any run reached (the grid's
optimum over-estimates the continuous one by a few per cent). A run counts as solved only if the
validator accepts its final path. ``OUT/summary.md`` covers every map and planner with results in ``OUT`` (a run
over some adds their rows); ``--table-only`` prints and writes nothing unless ``--out`` names where.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from fbnt_ompl.bench.tables import (add_results_arguments, in_order, md_head, md_row, report_failures,
                                    results_folder, with_machine, write_text)
from fbnt_ompl.cli.args import heuristic_scale
from fbnt_ompl.cli.commands import add_settings_arguments
from fbnt_ompl.core.shipped import data_dir
from fbnt_ompl.ompl.registry import ESTIMATE_READERS, HEURISTICS, OBJECTIVES, OPTIMISING

RESULTS = Path(__file__).resolve().parent / "results" / "heuristic"
MAPS = ("small_house", "depot", "willow_garage")
PLANNERS = tuple(p for p in OPTIMISING if p != "rrtstar")
"""The planners run by default, in table order: the optimising ones but RRT* (``--planners ... rrtstar``)."""
CONTROL = "euclidean-nopruning"
"""``--control``: BIT* with the Euclidean bound and pruning off, as it runs with the learned heuristic (which
separates the effect of the heuristic from that of switching pruning off)."""
WITHIN = 1.05
"""'Near-optimal' means a cost within 5 % of the optimum."""
WITHIN_1 = 1.01
"""The second column: within 1 % of the optimum."""


def optimum(world, robot_radius: float, queries: np.ndarray, objective: str, model) -> np.ndarray:
    """The optimal cost of each query under ``objective`` (FMM on the planning grid) -> ``[n]``."""
    from fbnt_ompl.field.speed import target_speed
    from fbnt_ompl.core.geodesic import geodesic_lengths

    d = world.dim
    speed = None if objective == "length" else (lambda sd: target_speed(sd, robot_radius, model.cfg.speed))
    return geodesic_lengths(world, robot_radius, queries[:, :d], queries[:, d:], speed=speed)


def path_cost(session, path: np.ndarray) -> float:
    """The objective's cost of a path: metres for length, seconds (``TravelTimeObjective.motion_cost``) for time."""
    if session.objective_name == "length":
        from fbnt_ompl.core.paths import path_length

        return float(path_length(path))
    return float(sum(session.objective.motion_cost(a, b) for a, b in zip(path[:-1], path[1:])))


def run_one(session, start, goal, horizon: float, opt: float) -> dict:
    """Solve one query for ``horizon`` seconds; the best cost over time from the planner's progress property."""
    from fbnt_ompl.ompl import ob
    from fbnt_ompl.ompl.setup import path_to_array, to_state

    ss, planner = session.ss, session.planner
    ss.clear()
    space = ss.getStateSpace()
    ss.setStartAndGoalStates(to_state(space, start), to_state(space, goal))
    ss.setup()
    props = planner.inner.getPlannerProgressProperties()
    best = props["best cost REAL"] if "best cost REAL" in props else props["best cost DOUBLE"]
    trace: list[tuple[float, float]] = []  # (seconds, best cost) whenever the best cost changes
    last = [-1.0]
    t0 = time.perf_counter()

    inner = planner.inner

    def stop() -> bool:
        t = time.perf_counter() - t0
        # a seeded planner is set up after the seeder has run (which polls this too): AIT*'s best cost reads 0
        # until its setup, so the property counts only once the planner is set up
        if t - last[0] >= 0.002 and inner.isSetup():
            last[0] = t
            try:
                c = float(best())
            except (RuntimeError, ValueError):
                c = math.inf
            if math.isfinite(c) and (not trace or c < trace[-1][1]):
                trace.append((t, c))
        return t >= horizon

    status = planner.solve(ob.PlannerTerminationCondition(ob.PlannerTerminationConditionFn(stop)))
    pdef = ss.getProblemDefinition()
    valid, final = False, None
    if pdef.hasExactSolution():
        path = path_to_array(pdef.getSolutionPath(), len(start))
        valid = session.validator(path, start, goal).valid
        final = path_cost(session, path)
    seed_s = getattr(planner, "last_stats", {}).get("seed_s")
    return {"status": str(status.getStatus()), "valid": bool(valid), "final_cost": final, "optimum": float(opt),
            "trace": trace, "seed_s": seed_s}


def per_call_us(session, heuristic: str, n: int = 2000) -> float:
    """Microseconds per call of what the option adds to the planner's search, timed from Python on random state
    pairs: the learned estimate (``fbnt-estimate``), else the motion heuristic (the learned one for ``fbnt``,
    the Euclidean bound otherwise)."""
    from fbnt_ompl.ompl.setup import to_state

    world, space, obj = session.scene.world, session.ss.getStateSpace(), session.objective
    rng = np.random.default_rng(0)
    pts = rng.uniform(world.lo, world.hi, (n, 2, world.dim))
    scoped = [(to_state(space, a), to_state(space, b)) for a, b in pts]  # owners of the states
    states = [(a.get(), b.get()) for a, b in scoped]
    call = obj.motionCostBestEstimate if heuristic == "fbnt-estimate" else obj.motionCostHeuristic
    t0 = time.perf_counter()
    for a, b in states:
        call(a, b)
    return 1e6 * (time.perf_counter() - t0) / n


def _job(args, job: tuple) -> int:
    """:func:`worker` for one (map, planner, heuristic)."""
    import copy

    one = copy.copy(args)
    one.worker = list(job)
    return worker(one)


def worker(args) -> int:
    """One (map, planner, heuristic): every query, written to one JSON."""
    import torch

    from fbnt_ompl.ompl import set_log_level
    from fbnt_ompl.core.io import write_json
    from fbnt_ompl.core.maps import load_map
    from fbnt_ompl.ompl.session import PlanSession

    torch.set_num_threads(1)
    set_log_level("error")
    map_name, planner, heuristic = args.worker
    out = Path(args.out)
    world = load_map(map_name)
    opt_data = json.loads((out / f"{map_name}.optimum.json").read_text())
    queries, opt = np.array(opt_data["queries"]), np.array(opt_data["optimum"])
    seed_options = {"seed_spacing": args.seed_spacing} if heuristic == "fbnt-seed" and args.seed_spacing else {}
    session = PlanSession(world, args.robot_radius, planner, seed=args.seed,
                          heuristic="euclidean" if heuristic == CONTROL else heuristic,
                          model=str(data_dir("models") / f"{map_name}.pt"), heuristic_scale=args.scale,
                          objective=args.objective, **seed_options)
    if heuristic == CONTROL:
        session.planner.inner.setPruning(False)
    d = world.dim
    runs = [run_one(session, q[:d], q[d:], max(args.budgets), o) for q, o in zip(queries, opt)]
    calls = dict(getattr(session.objective, "calls", {}))
    if hasattr(session.objective, "estimates"):
        calls["estimate"] = session.objective.estimates
    calls["per_call_us"] = round(per_call_us(session, heuristic), 2)
    write_json(out / f"{map_name}__{planner}__{heuristic}.json",
               {"map": map_name, "planner": planner, "heuristic": heuristic, "objective": args.objective,
                "scale": session.heuristic_scale, "budgets": args.budgets, "runs": runs, "heuristic_calls": calls})
    return 0


def _cost_at(trace, t: float) -> float:
    """Best cost reached by ``t`` seconds (inf before the first solution)."""
    c = math.inf
    for ti, ci in trace:
        if ti > t:
            break
        c = ci
    return c


def _time_to(trace, target: float) -> float:
    """Seconds until the best cost is at most ``target`` (inf if never)."""
    return next((t for t, c in trace if c <= target), math.inf)


def _fmt_time(v: float, horizon: float) -> str:
    return f"{v:.2f}" if math.isfinite(v) else f"> {horizon:g}"


def best_known(out: Path, m: str) -> np.ndarray | None:
    """Per query of map ``m``: the smaller of FMM's grid optimum and the lowest validated final cost of any
    run in ``out`` (FMM on the grid over-estimates the continuous optimum by a few per cent)."""
    f = out / f"{m}.optimum.json"
    if not f.exists():
        return None
    best = np.array(json.loads(f.read_text())["optimum"], float)
    for g in out.glob(f"{m}__*__*.json"):
        for i, r in enumerate(json.loads(g.read_text())["runs"]):
            if r["valid"] and r["final_cost"] is not None:
                best[i] = min(best[i], r["final_cost"])
    return best


def heuristic_table(out: Path, maps, planners, budgets) -> str:
    """Markdown: per map and planner, both heuristics side by side."""
    horizon = max(budgets)
    head = ["map", "planner", "heuristic", "solved", "first solution median [s]"]
    head += [f"cost / optimum @{b:g} s" for b in budgets]
    head += ["time to within 5 % median [s] (reached)", "within 1 % median [s] (reached)",
             "fbnt inside [ms] median", "calls per run", "us per call", "speed-up to within 5 % vs euclidean"]
    lines = [md_head(head)]
    for m in maps:
        opt = best_known(out, m)
        for p in planners:
            t5 = {}
            rows = {}
            for h in HEURISTICS + (CONTROL,):
                f = out / f"{m}__{p}__{h}.json"
                if not f.exists():
                    continue
                data = json.loads(f.read_text())
                runs = [{**r, "optimum": float(o)} for r, o in zip(data["runs"], opt)]
                ok = [r for r in runs if r["valid"]]
                firsts = [r["trace"][0][0] if r["trace"] else math.inf for r in ok]
                cells = [m, p, h + (f" (x{data['scale']:.2f})" if h == "fbnt" and data["scale"] != 1 else ""),
                         f"{len(ok)}/{len(runs)}", _fmt_time(float(np.median(firsts)) if firsts else math.inf, horizon)]
                for b in budgets:
                    ratios = [_cost_at(r["trace"], b) / r["optimum"] for r in ok
                              if math.isfinite(_cost_at(r["trace"], b)) and r["optimum"] > 0]
                    cells.append(f"{np.mean(ratios):.3f} ({len(ratios)})" if ratios else "-")
                times = [(_time_to(r["trace"], WITHIN * r["optimum"]) if r["valid"] else math.inf) for r in runs]
                t5[h] = float(np.median(times)) if times else math.inf
                reached = sum(math.isfinite(t) for t in times)
                cells.append(f"{_fmt_time(t5[h], horizon)} ({reached}/{len(runs)})")
                t1 = [(_time_to(r["trace"], WITHIN_1 * r["optimum"]) if r["valid"] else math.inf) for r in runs]
                cells.append(f"{_fmt_time(float(np.median(t1)), horizon)} ({sum(math.isfinite(t) for t in t1)}/"
                             f"{len(runs)})" if t1 else "-")
                seed_s = [r["seed_s"] for r in runs if r.get("seed_s") is not None]
                cells.append(f"{1e3 * np.median(seed_s):.1f}" if seed_s else "-")
                calls = data.get("heuristic_calls", {})
                n_calls = calls.get("estimate") if h == "fbnt-estimate" else (
                    calls.get("motion", 0) + calls.get("cost_to_go", 0) if "motion" in calls else None)
                cells.append(f"{n_calls / len(runs):,.0f}" if n_calls is not None and runs else "-")
                cells.append(f"{calls['per_call_us']:.1f}" if "per_call_us" in calls else "-")
                rows[h] = cells
            for h, cells in rows.items():
                if h != "euclidean" and "euclidean" in t5:
                    a, b = t5["euclidean"], t5[h]
                    if math.isfinite(b):
                        sp = f"{min(a, horizon) / b:.2f}x" + ("" if math.isfinite(a) else "+")
                    else:
                        sp = "-" if not math.isfinite(a) else f"< {a / horizon:.2f}x"
                    cells.append(sp)
                else:
                    cells.append("")
                lines.append(md_row(cells))
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", nargs="+", default=None, help=f"default: {' '.join(MAPS)}; with --table-only: those "
                    "to print (default: every map with results)")
    ap.add_argument("--planners", nargs="+", default=None, help=f"default: {' '.join(PLANNERS)}")
    ap.add_argument("--heuristics", nargs="+", default=["euclidean", "fbnt"], choices=HEURISTICS,
                    help="the ways to use the field to run (default: euclidean fbnt)")
    ap.add_argument("--objective", choices=OBJECTIVES, default="time", help="the planners' objective (default time)")
    add_settings_arguments(ap, "queries", "robot_radius", "seed", queries=30)
    ap.add_argument("--budgets", type=float, nargs="+", default=[0.5, 1.0, 2.0, 5.0])
    ap.add_argument("--scale", type=heuristic_scale, default=1.0,
                    help="factor on the learned heuristic, or 'auto' (calibrated)")
    ap.add_argument("--seed-spacing", type=float, default=None,
                    help="fbnt-seed: metres between seed states along the field's path (default: FieldSeeder's)")
    add_results_arguments(ap, "results/heuristic/OBJECTIVE", "runs (map, planner, heuristic)", force=False)
    ap.add_argument("--control", action="store_true", help=f"also run BIT* as '{CONTROL}' (see CONTROL)")
    args = ap.parse_args()
    out, write = results_folder(args, RESULTS / args.objective, "heuristic")
    asked_maps, asked_planners = args.maps, args.planners
    args.maps, args.planners = list(args.maps or MAPS), list(args.planners or PLANNERS)
    if not args.table_only:
        out.mkdir(parents=True, exist_ok=True)
        from fbnt_ompl.field.checkpoint import load_field
        from fbnt_ompl.core.io import write_json
        from fbnt_ompl.core.maps import load_map
        from fbnt_ompl.core.queries import sample_queries

        for m in args.maps:
            f = out / f"{m}.optimum.json"
            if not f.exists():
                world = load_map(m)
                model = load_field(data_dir("models") / f"{m}.pt", world)
                q = sample_queries(world, args.robot_radius, args.queries, seed=args.seed)
                write_json(f, {"queries": q, "optimum": optimum(world, args.robot_radius, q, args.objective, model)})
        todo = [(m, p, h) for m in args.maps for p in args.planners
                for h in tuple(args.heuristics) + ((CONTROL,) if args.control and p == "bitstar" else ())
                if not (out / f"{m}__{p}__{h}.json").exists()
                and (h != "fbnt-estimate" or p in ESTIMATE_READERS)]
        from fbnt_ompl.sweep.run import run_jobs

        report_failures(run_jobs(functools.partial(_job, args), todo, args.jobs, label="/".join), todo, "/".join)
    # summary.md holds every map and planner with results in the folder: a run over some adds its rows
    maps, planners = tabled(out, [] if args.table_only else args.maps, [] if args.table_only else args.planners)
    if args.table_only:
        print(summary_text(args, out, asked_maps or maps, asked_planners or planners))
    if write:
        text = summary_text(args, out, maps, planners)
        write_text(out / "summary.md", text)
        if not args.table_only:
            print(text)
    return 0


def tabled(out: Path, maps: list[str], planners: list[str]) -> tuple[list[str], list[str]]:
    """The maps and planners of a summary: those with results in ``out`` and those just run, defaults' order first."""
    have = [p.name[:-len(".json")].split("__") for p in out.glob("*__*__*.json")]
    names = {h[0] for h in have} | {p.name[:-len(".optimum.json")] for p in out.glob("*.optimum.json")} | set(maps)
    return in_order(names, MAPS), in_order({h[1] for h in have if len(h) == 3} | set(planners), PLANNERS)


def summary_text(args: argparse.Namespace, out: Path, maps: list[str], planners: list[str]) -> str:
    """``summary.md``: the table of ``maps`` x ``planners`` from the results in ``out``, with the machine and commit."""
    return with_machine(
        f"# Learned heuristic, objective {args.objective}\n\n"
        f"`python benchmarks/heuristic.py --objective {args.objective} --queries {args.queries}"
        f" --scale {args.scale}`; {args.queries} seeded queries per map, one run each for "
        f"{max(args.budgets):g} s; cost / optimum is the mean over queries solved by then (count in brackets); "
        "the optimum is the smaller of FMM's on the grid and the best cost any run reached.\n\n"
        + heuristic_table(out, maps, planners, args.budgets))


if __name__ == "__main__":
    sys.exit(main())
