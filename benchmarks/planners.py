"""Every baseline planner, raw and refined, beside the learned one, on the development suite: validated success by
range, planning time, and path quality against FMM's time-optimal path on the same queries.

    python benchmarks/planners.py                                   # every suite map (two maps at a time)
    python benchmarks/planners.py --maps small_house depot --queries 20
    python benchmarks/planners.py --table-only                      # print the tables of what exists

Each map is one ``fbnt-ompl bench`` (:func:`fbnt_ompl.bench.suite.run_suite`: ``ompl.tools.Benchmark``, the same
validator and records) of :data:`PLANNERS` on the map's seeded queries with its shipped checkpoint
``models/MAP.pt``, run as a task on a local Ray (:func:`fbnt_ompl.sweep.run.run_jobs`, ``--jobs`` at a time, one
torch thread each). It writes ``OUT/MAP.json`` (the bench summary) atomically, so a rerun resumes; ``--force``
reruns. ``OUT/summary.md`` and ``OUT/planners.png`` cover every map with results in ``OUT`` (a run over some maps
adds their rows); ``--table-only`` prints and writes nothing unless ``--out`` names where.

``+refine`` is the fbnt planner's refiner (shortcuts, then an elastic band on the TSDF speed) on any planner's exact
paths, inside its planning time; ``fbnt`` refines by default and ``fbnt+raw`` is its descent's path as found. A
planner and its refined variant draw the same random seeds (:func:`fbnt_ompl.ompl.registry.sampling_key`), so they
differ only by the refinement.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
import tempfile
from pathlib import Path

from field_suite import SUITE  # the development suite, declared once (benchmarks/field_suite.py)

from fbnt_ompl.bench.suite import training_key
from fbnt_ompl.bench.tables import (add_results_arguments, free_space, in_order, md_head, md_row, report_failures,
                                    results_folder, with_machine, write_text)
from fbnt_ompl.cli.commands import add_settings_arguments
from fbnt_ompl.ompl.registry import DEMO_PLANNERS
from fbnt_ompl.core.shipped import data_dir

RESULTS = Path(__file__).resolve().parent / "results" / "planners"
PLANNERS = tuple(p for p in DEMO_PLANNERS.split(",") if p != "fbnt+repair")
"""Each planner raw and refined (the demo's planners, :data:`fbnt_ompl.ompl.registry.DEMO_PLANNERS`, less
fbnt+repair)."""
BINS = ("0-6", "6-12", "12-25", "25-50", "50+")
NEAR_MEDIAN, NEAR_P90 = 1.05, 1.10
"""'Near-optimal': travel time within 5 % of FMM's path at the median and 10 % at p90 (queries both solved)."""
Y_TOP = 1.6
"""The figure's travel-time ratios end here."""
MIN_SUCCESS = 0.98
"""A planner counts for 'the best time to a near-optimal path' only at this validated success or more."""


def worker(args, map_name: str) -> int:
    """One map: every planner on its seeded queries, the bench summary written to ``OUT/MAP.json``."""
    import torch

    from fbnt_ompl.bench.suite import parse_specs, run_suite
    from fbnt_ompl.core.collision import CollisionModel
    from fbnt_ompl.core.io import write_json
    from fbnt_ompl.core.maps import load_map
    from fbnt_ompl.core.queries import sample_queries
    from fbnt_ompl.ompl import set_log_level

    torch.set_num_threads(1)
    set_log_level("error")
    world = load_map(map_name)
    collision = CollisionModel(world, args.robot_radius)
    queries = sample_queries(world, args.robot_radius, args.queries, seed=args.seed, collision=collision)
    specs = parse_specs(",".join(args.planners))
    with tempfile.TemporaryDirectory() as tmp:  # the OMPL logs and databases stay out of the results
        result = run_suite(world, args.robot_radius, specs, queries, args.time_limit, tmp, seed=args.seed,
                           model_path=str(data_dir("models") / f"{map_name}.pt"), progress=False,
                           collision=collision)
    summary = dict(result["summary"])
    summary.pop("files", None)
    summary["free_area_m2"], summary["dim"] = round(world.free_area, 1), world.dim  # m^3 in 3D
    from fbnt_ompl.bench.machine import machine_line

    summary["machine"] = machine_line()  # the run's machine and commit (the summary's last line is the table's)
    write_json(Path(args.out) / f"{map_name}.json", summary)
    return 0


def _fmt(v, spec: str = ".2f") -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def load(out: Path, maps: list[str]) -> dict[str, dict]:
    """The summaries of ``maps`` that exist in ``out``."""
    return {m: json.loads((out / f"{m}.json").read_text()) for m in maps if (out / f"{m}.json").exists()}


def build_s(summary: dict, planner: str):
    """The once-per-map cost of ``planner`` on a map (seconds): the field's training, LazyPRM's roadmap (its warm-up
    queries), gridastar's costmap; None for none."""
    extra = summary.get("extra", {})
    base = planner.split("+")[0]
    if base == "fbnt":
        return extra.get(training_key("fbnt"))
    for kind in ("roadmap", "costmap"):
        if f"{planner} {kind} build [s]" in extra:
            return extra[f"{planner} {kind} build [s]"]
    return None


def planner_table(results: dict[str, dict]) -> str:
    """Success (validated) overall and by geodesic range, median planning time and quality against FMM."""
    head = (["map", "planner", "success"] + [f"{b} m" for b in BINS]
            + ["median time [ms]", "time / FMM median", "p90", "length / geodesic", "clearance / FMM's",
               "once per map [s]"])
    lines = [md_head(head)]
    for m, s in results.items():
        for p, st in s["planners"].items():
            q = s.get("quality", {}).get(p, {})
            rng = {r["bin"]: r for r in s.get("by_range", {}).get(p, [])}
            bins = [f"{r['success']:.0%} ({r['queries']})" if r.get("queries") else "–"
                    for r in (rng.get(b, {}) for b in BINS)]
            time_ms = st["time"]["median"] * 1e3 if st.get("time") else None
            ratios = [q.get("time_ratio", {}).get("median"), q.get("time_ratio", {}).get("p90"),
                      q.get("length_ratio", {}).get("median"), q.get("clearance", {}).get("ratio")]
            lines.append(md_row([m, p, f"{st['success_rate']:.1%}", *bins, _fmt(time_ms, ".1f"),
                                 *map(_fmt, ratios), _fmt(build_s(s, p), ".3g")]))
    return "\n".join(lines)


def near_optimal(summary: dict) -> list[tuple[float, str]]:
    """``[(median planning time s, planner)]`` of the planners with near-optimal paths (:data:`NEAR_MEDIAN`,
    :data:`NEAR_P90`) at :data:`MIN_SUCCESS` or more on a map, fastest first (FMM, the reference, qualifies)."""
    out = []
    for p, st in summary["planners"].items():
        q = summary.get("quality", {}).get(p, {}).get("time_ratio", {})
        if (st.get("time") and st["success_rate"] >= MIN_SUCCESS
                and q.get("median", math.inf) <= NEAR_MEDIAN and q.get("p90", math.inf) <= NEAR_P90):
            out.append((st["time"]["median"], p))
    return sorted(out)


def best_table(results: dict[str, dict]) -> str:
    """Per map (by free area): the fastest planners to a near-optimal path, and what each costs once per map."""
    lines = [md_head(["map", "free area [m^2]", "fastest near-optimal (median ms)", "next", "fastest without training",
                      "fbnt (ms; training min)"])]
    for m, s in sorted(results.items(), key=lambda kv: kv[1].get("free_area_m2", 0.0)):
        ranked = near_optimal(s)
        cell = [f"{p} ({t * 1e3:.1f})" for t, p in ranked]
        untrained = next((c for (t, p), c in zip(ranked, cell) if not p.startswith("fbnt")), "none")
        fb = s["planners"].get("fbnt", {})
        train = build_s(s, "fbnt")
        fbnt = (f"{fb['time']['median'] * 1e3:.1f}; {train / 60:.0f}" if fb.get("time") and train is not None
                else "–")
        lines.append(md_row([m, free_space(s), cell[0] if cell else "none",
                             cell[1] if len(cell) > 1 else "–", untrained, fbnt]))
    return "\n".join(lines)


def figure(results: dict[str, dict], path: Path) -> None:
    """Median planning time (log) against travel time / FMM's (median, bar to p90, cut at :data:`Y_TOP`; a median
    above it is a triangle on the top edge) per planner, one panel a map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    from fbnt_ompl.core.io import atomic_write

    n = len(results)
    cols = min(n, 5)
    rows = max(1, math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.0 * rows), squeeze=False)
    colours = plt.get_cmap("tab10")
    bases = sorted({p.split("+")[0] for s in results.values() for p in s["planners"]})
    for ax, (m, s) in zip(axes.flat, results.items()):
        for p, st in s["planners"].items():
            q = s.get("quality", {}).get(p, {}).get("time_ratio", {})
            if not st.get("time") or "median" not in q:
                continue
            c = colours(bases.index(p.split("+")[0]) % 10)
            refined = p.endswith("+refine") or p == "fbnt"
            x, y = st["time"]["median"] * 1e3, q["median"]
            if y > Y_TOP:  # off the scale: a triangle on the top edge
                ax.plot([x], [Y_TOP], "^", mfc=c if refined else "none", mec=c, ms=6, clip_on=False)
                continue
            top = min(q.get("p90", y), Y_TOP)
            ax.errorbar([x], [y], yerr=[[0.0], [max(top - y, 0.0)]], fmt="o" if refined else "s",
                        mfc=c if refined else "none", mec=c, ecolor=c, ms=5, capsize=2)
        ax.axhline(NEAR_MEDIAN, ls=":", c="0.5", lw=0.8)
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_ylim(0.97, Y_TOP)
        ax.set_title(f"{m} ({s.get('free_area_m2', 0):.0f} m$^{s.get('dim', 2)}$)", fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[n:]:
        ax.axis("off")
    handles = [plt.Line2D([], [], marker="o", ls="", c=colours(k % 10), label=b) for k, b in enumerate(bases)]
    handles += [plt.Line2D([], [], marker="s", ls="", mfc="none", c="0.3", label="raw (open)"),
                plt.Line2D([], [], marker="o", ls="", c="0.3", label="refined (filled)"),
                plt.Line2D([], [], marker="^", ls="", mfc="none", c="0.3", label=f"median > {Y_TOP:g}")]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    fig.supxlabel("median planning time [ms]", fontsize=9, y=0.06)
    fig.supylabel("travel time / FMM's path (median, bar to p90)", fontsize=9)
    fig.tight_layout(rect=(0.02, 0.08, 1, 1))
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=110)
    plt.close(fig)


def tabled(out: Path, ran: list[str]) -> list[str]:
    """The maps of a summary: those with results in ``out`` and those just run, suite order first."""
    return in_order({p.stem for p in out.glob("*.json")} | set(ran), SUITE)


def summary_text(args: argparse.Namespace, results: dict[str, dict]) -> str:
    """``summary.md``: the tables of ``results``, with the command, the settings, the machine and the commit."""
    first = next(iter(results.values()), {}).get("config", {})
    return with_machine(
        "# Planners raw and refined on the development suite\n\n"
        f"`python benchmarks/planners.py --queries {first.get('n_queries', args.queries)} --time-limit "
        f"{first.get('time_limit', args.time_limit):g}`: seeded queries per map (seed {first.get('seed', args.seed)}),"
        f" robot radius {first.get('robot_radius', args.robot_radius)} m, shipped checkpoints `models/MAP.pt`. "
        "Success counts validator-accepted paths; by range, the geodesic length of the query (queries in "
        "brackets). Quality is against FMM's time-optimal path on the queries both solved (travel time under the "
        "TSDF speed). 'Once per map' is the field's training, LazyPRM's roadmap (its warm-up queries) or "
        "gridastar's costmap (without the planning grid's signed distance where fmm's set-up made it first; "
        "`benchmarks/grid_astar.py` times the whole build).\n\n" + planner_table(results)
        + f"\n\nThe best time to a near-optimal path (travel time / FMM's at most {NEAR_MEDIAN:g} at the median and "
        f"{NEAR_P90:g} at p90, validated success at least {MIN_SUCCESS:.0%}), maps by "
        "free area:\n\n" + best_table(results) + runs_text(results))


def runs_text(results: dict[str, dict]) -> str:
    """A line per map whose result records the run's machine and commit (maps run before it was recorded have
    none)."""
    lines = [f"- {m}: {s['machine']}" for m, s in results.items() if s.get("machine")]
    return "\n\nRuns:\n\n" + "\n".join(lines) if lines else ""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", nargs="+", default=None, help="default: every suite map; with --table-only: those "
                    "to print (default: every map with results)")
    ap.add_argument("--planners", nargs="+", default=list(PLANNERS), help=f"default: {' '.join(PLANNERS)}")
    add_settings_arguments(ap, "queries", "time_limit", "robot_radius", "seed", time_limit=5.0)
    add_results_arguments(ap, "benchmarks/results/planners")
    args = ap.parse_args()
    out, write = results_folder(args, RESULTS, "planners")
    asked = args.maps
    maps = list(asked or SUITE)
    missing = [m for m in maps if not args.table_only and not (data_dir("models") / f"{m}.pt").exists()]
    if missing:
        print(f"planners: error: no shipped checkpoint models/{missing[0]}.pt (train one with "
              f"'fbnt-ompl train {missing[0]} -o models/{missing[0]}.pt')", file=sys.stderr)
        return 2
    if not args.table_only:
        out.mkdir(parents=True, exist_ok=True)
        todo = [m for m in maps if args.force or not (out / f"{m}.json").exists()]
        from fbnt_ompl.sweep.run import run_jobs

        report_failures(run_jobs(functools.partial(worker, args), todo, args.jobs), todo)
    # the summary and the figure hold every map with results in the folder: a run over some maps adds its rows
    every = load(out, tabled(out, [] if args.table_only else maps))
    if args.table_only:
        print(summary_text(args, load(out, asked) if asked else every))
    if write and every:
        text = summary_text(args, every)
        write_text(out / "summary.md", text)
        figure(every, out / "planners.png")
        if not args.table_only:
            print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
