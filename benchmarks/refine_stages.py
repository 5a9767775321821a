"""The refiner's staged elastic band against the one-stage band, on the development suite, in one process per map.

    python benchmarks/refine_stages.py                       # every suite map, 100 queries each
    python benchmarks/refine_stages.py --maps small_house cabin --queries 50

Per map: the fbnt planner with the shipped checkpoint ``models/MAP.pt`` and its default settings, once with the
default :attr:`~fbnt_ompl.descent.refine.PathRefiner.stages` (coarse to fine, with the one-stage fallback) and once
with ``stages=()`` (the one-stage band of ``iterations`` at ``spacing``), through one OMPL SimpleSetup set up and
warmed once; per query the two refiners in turn, so that the machine's noise meets both alike. Every path is judged
by the validator.

Printed per map: validated success of each, median and p90 planning time of each and the ratio of the medians, and
the travel time under S* of the staged paths over the one-stage paths on the same queries (median, mean, p90, the
largest; below 1: faster paths). The figures of each map go to ``OUT/MAP.json`` (``benchmarks/results/refine_stages/``
unless ``--out``), the table with the machine and commit to stdout and ``OUT/summary.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from field_suite import SUITE  # the development suite, declared once (benchmarks/field_suite.py)
from query_speed import solve_summary  # the planning-time summary of PlanSession records, declared once

from fbnt_ompl.bench.machine import machine_line
from fbnt_ompl.bench.tables import in_order, md_head, md_row, write_text

RESULTS = Path(__file__).resolve().parent / "results" / "refine_stages"


def run_map(map_name: str, n_queries: int, robot_radius: float, seed: int, time_limit: float) -> dict:
    """Both refiners on the map's queries (see the module docstring); the map's figures."""
    from fbnt_ompl.core.maps import load_map
    from fbnt_ompl.core.queries import sample_queries
    from fbnt_ompl.core.shipped import data_dir
    from fbnt_ompl.ompl import set_log_level
    from fbnt_ompl.ompl.session import PlanSession

    set_log_level("error")
    world = load_map(map_name)
    d = world.dim
    queries = sample_queries(world, robot_radius, n_queries, seed=seed)
    session = PlanSession(world, robot_radius, "fbnt", seed=seed, model=str(data_dir("models") / f"{map_name}.pt"))
    planner = session.planner
    refiners = {"staged": planner.refiner, "one-stage": dataclasses.replace(planner.refiner, stages=())}
    for r in refiners.values():  # set-up and warm-up of both
        planner.refiner = r
        session.solve(queries[0, :d], queries[0, d:], time_limit)
    records = {name: [] for name in refiners}
    for q in queries:
        for name, r in refiners.items():
            planner.refiner = r
            records[name].append(session.solve(q[:d], q[d:], time_limit))
    planner.refiner = refiners["staged"]
    out = {"map": map_name, "queries": len(queries), "robot_radius": robot_radius, "refiners": {}}
    ok = {}
    for name, recs in records.items():
        out["refiners"][name], ok[name] = solve_summary(recs)
    both = ok["staged"] & ok["one-stage"]
    travel = refiners["one-stage"].time  # seconds under S* of a polyline
    ratio = np.array([travel(a["path"]) / travel(b["path"])
                      for a, b, k in zip(records["staged"], records["one-stage"], both) if k])
    out["time_ratio"] = {"median": float(np.median(ratio)), "mean": float(ratio.mean()),
                         "p90": float(np.percentile(ratio, 90)), "max": float(ratio.max()), "n": int(len(ratio))}
    out["speed_ratio"] = out["refiners"]["staged"]["median_ms"] / out["refiners"]["one-stage"]["median_ms"]
    return out


def table(results: list[dict]) -> str:
    lines = [md_head(("map", "success staged, one-stage", "median [ms] staged, one-stage", "ratio",
                      "p90 [ms] staged, one-stage", "travel time staged / one-stage (median, mean, p90, max)"))]
    for res in results:
        a, b, t = res["refiners"]["staged"], res["refiners"]["one-stage"], res["time_ratio"]
        lines.append(md_row((res["map"], f"{a['success']:.0%}, {b['success']:.0%}",
                             f"{a['median_ms']:.2f}, {b['median_ms']:.2f}", f"{res['speed_ratio']:.2f}x",
                             f"{a['p90_ms']:.1f}, {b['p90_ms']:.1f}",
                             f"{t['median']:.4f}, {t['mean']:.4f}, {t['p90']:.4f}, {t['max']:.3f}")))
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", nargs="+", default=list(SUITE), help="maps (default: the development suite)")
    ap.add_argument("--queries", type=int, default=100, help="seeded queries per map (default 100)")
    ap.add_argument("--robot-radius", type=float, default=0.2, help="robot radius in metres (default 0.2)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the queries (default 0)")
    ap.add_argument("--time-limit", type=float, default=10.0, help="seconds per query (default 10)")
    ap.add_argument("--out", type=Path, default=RESULTS, help=f"results folder (default {RESULTS})")
    args = ap.parse_args()
    from fbnt_ompl.core.errors import InputError
    from fbnt_ompl.core.maps import load_map
    from fbnt_ompl.core.shipped import data_dir

    try:  # every map and its shipped field checked before the long work
        for m in args.maps:
            load_map(m)
            if not (data_dir("models") / f"{m}.pt").is_file():
                raise InputError(f"map '{m}': no shipped field models/{m}.pt (train one with fbnt-ompl train)")
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    for m in args.maps:
        res = run_map(m, args.queries, args.robot_radius, args.seed, args.time_limit)
        res["command"] = "python benchmarks/refine_stages.py " + " ".join(sys.argv[1:])
        res["machine"] = machine_line()
        write_text(args.out / f"{m}.json", json.dumps(res, indent=1))
        print(table([res]).splitlines()[-1], flush=True)
    results = [json.loads((args.out / f"{m}.json").read_text()) for m in in_order(
        [p.stem for p in args.out.glob("*.json")], list(SUITE))]
    text = table(results) + "\n\n" + "\n".join(f"- {r['map']}: `{r['command']}`; {r['machine']}" for r in results)
    write_text(args.out / "summary.md", "# The staged elastic band against the one-stage band\n\n" + text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
