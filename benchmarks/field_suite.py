"""The field on the whole development suite: train (or load) a field per map, report success by query range.

    python benchmarks/field_suite.py [--name default] [--config FIELD.yaml] [--maps MAP ...] [--jobs 2]
                                     [--queries 200] [--evaluate MODELS_DIR] [--out DIR]
                                     [--method fbnt|ntfields|pntfields] [--parameters N] [--time-budget S]

``--method`` trains that representation with its default config (``method_config``), ``--parameters`` sets its
size (``fbnt-ompl train --parameters`` for ntfields/pntfields; for fbnt, which the package sizes by ``--hidden``,
two sine layers of the width whose field has the parameter count nearest N on the map), ``--time-budget`` trains each
map for S CPU seconds instead of the epochs (``benchmarks/paper_tables.py`` compares the methods that way).

Each map is a task on a local Ray (:func:`fbnt_ompl.sweep.run.run_jobs`: ``--jobs`` at a time, one torch thread
each) and writes ``OUT/MAP.json`` (and ``OUT/MAP.pt`` when it trains, by :func:`fbnt_ompl.pipeline.train_and_save`)
atomically, so an interrupted suite resumes where it
stopped: maps whose JSON exists are skipped (``--force`` redoes them). ``--evaluate DIR`` loads
``DIR/MAP.pt`` instead of training (into the same folder, it keeps the training run's figures and
log). Figures per map: parameters, subdomains kept, training time,
T against FMM (median relative error), Eikonal residual, and validator-judged success of the
planner's descent (eq. 9 + clearance guard + one-sided fallback) on ``--queries`` seeded queries,
per geodesic-length bin (unit-speed FMM from the start) and overall. The table goes to stdout and
``OUT/summary.md`` with the machine and commit; the summary and ``success_by_range.png`` cover every map with a report
in ``OUT``, so a run over some maps adds or replaces their rows and keeps the others'. ``--table-only`` prints the
tables of what exists and writes nothing, unless ``--out`` names where to write them.
"""

from __future__ import annotations

import argparse
import copy
import functools
import json
import logging
import sys
import time
from pathlib import Path

from fbnt_ompl.bench.tables import (add_results_arguments, free_space, in_order, md_head, md_row, report_failures,
                                    results_folder, with_machine, write_text)
from fbnt_ompl.cli.commands import add_settings_arguments
from fbnt_ompl.field.config import METHODS

SUITE = ("small_house", "depot", "willow_garage", "building_31", "atkinson_1f", "smoothers_world", "den520d",
         "room-64-64-8", "cabin", "auburn", "two_storey")
"""The development suite: every real map of the project's shared maps, two generated plans and the generated 3D
building (``maps/SOURCES.md``)."""

RESULTS = Path(__file__).resolve().parent / "results" / "field_suite"

TRAINING_KEYS = ("epochs", "steps", "best_loss", "pairs_per_s", "interrupted", "rollbacks", "mined_s", "held_out",
                 "stopped_early")
"""Report fields only a training run knows: ``--evaluate`` into the same folder keeps them."""


def worker(args: argparse.Namespace) -> int:
    """Train (with the library's pipeline) or load the field of one map and write its report JSON."""
    import torch

    from fbnt_ompl.core.io import write_json
    from fbnt_ompl.core.maps import load_map
    from fbnt_ompl.evaluate.report import full_report
    from fbnt_ompl.field.checkpoint import load_field
    from fbnt_ompl.pipeline import train_and_save
    from fbnt_ompl.train.options import TrainOptions
    from fbnt_ompl.train.trainer import epoch_pairs

    torch.set_num_threads(1)
    out = Path(args.out)
    world = load_map(getattr(args, "map_file", None) or args.worker)
    t0 = time.perf_counter()
    if args.evaluate:
        model = load_field(Path(args.evaluate) / f"{args.worker}.pt", world)
        meta = getattr(model, "meta", {}) or {}
        train_s = (meta.get("extra") or {}).get("train_s")
        graph = None
        if not args.no_chains:
            from fbnt_ompl.descent.subgoals import field_graph

            graph = field_graph(model, world)
        rep = full_report(model, world, None, n_queries=args.queries, graph=graph, chains=not args.no_chains,
                          quality=not args.no_quality)
        report_s = round(time.perf_counter() - t0, 1)
    else:
        options = TrainOptions(method=None if args.config else args.method, config=args.config,
                               parameters=args.parameters if args.method != "fbnt" and not args.config else None,
                               time_budget=args.time_budget)
        if args.method == "fbnt" and args.parameters:
            options.hidden = fbnt_hidden(world, options, args.robot_radius, args.parameters)
        cfg = options.resolve(world.dim, robot_radius=args.robot_radius, seed=0)
        trained = train_and_save(world, cfg, out / f"{args.worker}.pt", report_queries=args.queries, progress=False,
                                 chains=not args.no_chains, quality=not args.no_quality)
        model, rep, train_s, report_s = trained.model, trained.report, trained.result.seconds, trained.report_s
    earlier = out / f"{args.worker}.json"
    if args.evaluate and earlier.exists():  # keep the figures of the training run that made the checkpoint
        trained_before = json.loads(earlier.read_text())
        for k in TRAINING_KEYS:
            if k in trained_before:
                rep.setdefault(k, trained_before[k])
    rep.update({"free_area_m2": round(world.free_area, 1), "dim": world.dim, "variant": args.name, "train_s": train_s,
                "method": model.cfg.method, "pairs_per_epoch": epoch_pairs(world, model.cfg), "report_s": report_s,
                "config": model.cfg.to_dict()})
    write_json(out / f"{args.worker}.json", rep)
    return 0


def _map_job(args: argparse.Namespace, files: dict, m: str) -> int:
    """:func:`worker` for map ``m``: a shipped name, or a map file (``files``: its path as the driver found it)."""
    job = copy.copy(args)
    job.worker, job.map_file = m, files.get(m)
    return worker(job)


def fbnt_hidden(world, options, robot_radius: float, target: int) -> str | None:
    """``--hidden`` of an FB-NTFields field of ``options`` on ``world`` (``TrainOptions.hidden``, the package's
    sizing of fbnt): two sine layers of the width, 2 to 511, whose field has the parameter count nearest ``target``
    (``TimeField.n_params`` on the map's subdomains, a coarse level included). None when the options train
    another method (a ``--config`` of ntfields or pntfields)."""
    from fbnt_ompl.field.decomposition import Decomposition
    from fbnt_ompl.field.fbnt import TimeField

    cfg = options.resolve(world.dim, robot_radius=robot_radius, seed=0)
    if cfg.method != "fbnt":
        return None
    dec = Decomposition.build(world, cfg.decomposition)

    def count(width: int) -> int:
        cfg.model.hidden = (width, width)
        return TimeField(dec, cfg).n_params()

    lo, hi = 2, 511  # the count grows with the width: the first width at or above the target, and the one below
    while lo < hi:
        mid = (lo + hi) // 2
        lo, hi = (mid + 1, hi) if count(mid) < target else (lo, mid)
    h = min((w for w in (lo - 1, lo) if w >= 2), key=lambda w: abs(count(w) - target))
    return f"{h},{h}"


def _cell(rows: list, i: int) -> str:
    r = rows[i]
    return f"{100 * r['success']:.0f} % ({r['queries']})" if r["queries"] else "-"


def success_table(out: Path, maps: list[str], key: str = "success_guarded") -> str:
    """Markdown table of the reports in ``out`` for ``maps`` (missing maps say so); ``key`` picks the descent:
    ``success_guarded`` the planner's (with subgoal chains), ``success_field`` the field's own (no chains)."""
    from fbnt_ompl.evaluate.report import RANGE_BINS, bin_label

    bins = [bin_label(lo, hi) for lo, hi in zip(RANGE_BINS[:-1], RANGE_BINS[1:])]
    head = ["map", "free m^2", "parameters (subdomains)", "training [s]", "T vs FMM median", "Eikonal mean"]
    head += [f"{b} m" for b in bins] + ["overall", "bins >= 97 %"]
    lines = [md_head(head)]
    for m in maps:
        p = out / f"{m}.json"
        rep = json.loads(p.read_text()) if p.exists() else {}
        if key not in rep:
            lines.append(md_row([m, "not run"] + [""] * (len(head) - 2)))
            continue
        s = rep[key]
        rows = s["by_range"]
        counted = [r for r in rows if r["queries"] >= 10]
        met = sum(r["success"] >= 0.97 for r in counted)
        ts = rep.get("train_s")
        shape = f"{rep['subdomains_kept']}" if rep.get("method", "fbnt") == "fbnt" else "one network"
        cells = [m, free_space(rep), f"{rep['parameters']:,} ({shape})",
                 f"{ts:.0f}" if ts is not None else "-", f"{rep['fmm_relative_error']['median']:.3f}",
                 f"{rep['eikonal_residual']['mean']:.3f}"]
        cells += [_cell(rows, i) for i in range(len(rows))]
        cells += [f"**{100 * s['success']:.1f} %** ({s['solved']}/{s['queries']})", f"{met} of {len(counted)}"]
        lines.append(md_row(cells))
    return "\n".join(lines)


QUALITY_ROWS = (("success_guarded", "planner"), ("success_unrefined", "planner, unrefined"),
                ("success_field", "field's own descent"), ("success", "eq. 9 alone"))
"""The descents of the quality table: report key, name."""


def _q(x, fmt: str = "{:.2f}") -> str:
    return "-" if x is None else fmt.format(x)


def quality_table(out: Path, maps: list[str]) -> str:
    """Path quality against FMM's time-optimal path per map and descent (issue 24's goals 1 and 3): travel time /
    FMM path's (median, p90), length / geodesic (median), minimum clearance / FMM path's (medians), and T / the
    optimal travel time (median, p95) of the field on the same queries."""
    head = ["map", "descent", "success", "compared", "time / FMM median", "p90", "length / geodesic",
            "clearance [m] (FMM's)", "clearance ratio", "T / optimum median", "p95"]
    lines = [md_head(head)]
    for m in maps:
        p = out / f"{m}.json"
        rep = json.loads(p.read_text()) if p.exists() else {}
        if "bound" not in rep:
            continue
        b = rep["bound"]
        for key, name in QUALITY_ROWS:
            if "quality" not in rep.get(key, {}):
                continue
            s, qd = rep[key], rep[key]["quality"]
            c = qd["clearance"]
            lines.append(md_row([
                m, name, f"{100 * s['success']:.1f} %", str(qd["queries"]), _q(qd["time_ratio"]["median"]),
                _q(qd["time_ratio"]["p90"]), _q(qd["length_ratio"]["median"]),
                f"{_q(c['median_m'], '{:.3f}')} ({_q(c['fmm_median_m'], '{:.3f}')})", _q(c["ratio"]),
                _q(b["median"]), _q(b["p95"])]))
    return "\n".join(lines)


GOAL_AREA_M2 = 1100.0
"""Issue 24's goal 2: maps up to this free area need every range bin at 97 %, larger ones 90 % beyond 25 m."""


def goal_checks(rep: dict) -> dict:
    """Issue 24's three goals for one map's report: for each, the figures it is judged on and whether it is met
    (None where the report lacks them). Goal 1: the planner at 100 % validated success, its paths' travel time at
    most 1.05x FMM path's at the median and 1.25x at p90, length at most 1.10x the geodesic, clearance at least
    0.8x FMM path's (planning time is measured by ``fbnt_planner.py``, not here). Goal 2: the field's own descent
    at least 97 % in every bin of at least 10 queries on maps up to ``GOAL_AREA_M2``, else 90 % in the bins beyond
    25 m. Goal 3: T / the optimal travel time with a median of at least 0.93 and a p95 of at most 1.02."""
    out: dict = {"goal1": None, "goal2": None, "goal3": None}
    g = rep.get("success_guarded", {})
    if "quality" in g:
        q = g["quality"]
        figs = (g["success"], q["time_ratio"]["median"], q["time_ratio"]["p90"], q["length_ratio"]["median"],
                q["clearance"]["ratio"])
        if None not in figs:
            out["goal1"] = (figs, figs[0] >= 1.0 and figs[1] <= 1.05 and figs[2] <= 1.25 and figs[3] <= 1.10
                            and figs[4] >= 0.8)
    f = rep.get("success_field", {})
    if "by_range" in f:
        large = rep.get("free_area_m2", 0.0) > GOAL_AREA_M2
        need = 0.90 if large else 0.97
        rows = [r for i, r in enumerate(f["by_range"]) if r["queries"] >= 10 and (not large or i >= 3)]
        worst = min(rows, key=lambda r: r["success"]) if rows else None
        out["goal2"] = ((worst["bin"], worst["success"], need), worst["success"] >= need) if worst else None
    b = rep.get("bound", {})
    if b.get("median") is not None and b.get("p95") is not None:
        out["goal3"] = ((b["median"], b["p95"]), b["median"] >= 0.93 and b["p95"] <= 1.02)
    return out


def goals_table(out: Path, maps: list[str]) -> str:
    """Issue 24's three goals per map (:func:`goal_checks`): the figures and whether each is met."""
    head = ["map", "free m^2", "goal 1: planner success, time / FMM median, p90, length, clearance ratio", "met",
            "goal 2: own descent, worst bin (needed)", "met", "goal 3: T / optimum median, p95", "met"]
    lines = [md_head(head)]
    mark = lambda c: "-" if c is None else ("**yes**" if c[1] else "no")  # noqa: E731
    for m in maps:
        p = out / f"{m}.json"
        if not p.exists():
            continue
        rep = json.loads(p.read_text())
        c = goal_checks(rep)
        g1 = "-" if c["goal1"] is None else "{:.1f} %, {:.2f}, {:.2f}, {:.2f}, {:.2f}".format(
            100 * c["goal1"][0][0], *c["goal1"][0][1:])
        g2 = "-" if c["goal2"] is None else "{} m: {:.1f} % ({:.0f} %)".format(
            c["goal2"][0][0], 100 * c["goal2"][0][1], 100 * c["goal2"][0][2])
        g3 = "-" if c["goal3"] is None else "{:.2f}, {:.2f}".format(*c["goal3"][0])
        lines.append(md_row([m, free_space(rep), g1, mark(c["goal1"]), g2, mark(c["goal2"]), g3,
                             mark(c["goal3"])]))
    return "\n".join(lines)


def kinds_table(out: Path, maps: list[str]) -> str:
    """Failure kinds of the field's own descent per map, and how many queries the subgoal chains added."""
    from fbnt_ompl.evaluate.diagnose import KINDS

    lines = [md_head(["map", *KINDS, "chained by subgoals", "subgoal graph (nodes, edges, build s)"])]
    for m in maps:
        p = out / f"{m}.json"
        rep = json.loads(p.read_text()) if p.exists() else {}
        if "success_field" not in rep:
            continue
        k = rep["success_field"]["failure_kinds"]
        g = rep.get("subgoal_graph", {})
        lines.append(md_row([m, *(k.get(x, 0) for x in KINDS), rep.get("success_guarded", {}).get("chained", "-"),
                             f"{g.get('nodes')}, {g.get('edges')}, {g.get('build_s')}"]))
    return "\n".join(lines)


def plot(out: Path, maps: list[str], path: Path) -> bool:
    """Success per range bin, one line per map: the planner's descent (solid) and the field's own (dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fbnt_ompl.core.plot import save_figure

    fig, ax = plt.subplots(figsize=(8, 5))
    drawn = False
    present = [m for m in maps if (out / f"{m}.json").exists()]
    colours = plt.get_cmap("tab10").colors
    for k, m in enumerate(present):
        rep = json.loads((out / f"{m}.json").read_text())
        for key, style in (("success_guarded", "-o"), ("success_field", "--x")):
            if key not in rep:
                continue
            rows = [(i, r) for i, r in enumerate(rep[key]["by_range"]) if r["queries"] >= 10]
            if rows:
                ax.plot([i for i, _ in rows], [100 * r["success"] for _, r in rows], style,
                        color=colours[k % len(colours)], label=m if key == "success_guarded" or
                        "success_guarded" not in rep else None)
                drawn = True
    if not drawn:
        plt.close(fig)
        return False
    ax.set_xticks(range(5), ["0-6", "6-12", "12-25", "25-50", "50+"])
    ax.set_xlabel("geodesic length of the query [m] (bins with >= 10 queries)")
    ax.set_ylabel("validated success [%]")
    ax.axhline(97, color="grey", lw=0.8, ls=":")
    ax.set_title("solid: planner's descent (with subgoal chains); dashed: the field's own descent")
    ax.legend(fontsize=8, loc="lower left")
    save_figure(fig, path)
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--name", default="default", help="variant name (results go to results/field_suite/NAME)")
    ap.add_argument("--config", default=None, help="FieldConfig YAML of the variant (default: the defaults)")
    ap.add_argument("--method", default="fbnt", choices=METHODS,
                    help="representation to train (its default config; ignored with --config)")
    ap.add_argument("--parameters", type=int, default=None,
                    help="target parameter count (fbnt: the width of its two sine layers that comes nearest)")
    ap.add_argument("--time-budget", type=float, default=None, metavar="SECONDS",
                    help="train each map for this many seconds (TrainConfig.time_budget_s) instead of the epochs")
    ap.add_argument("--no-chains", action="store_true",
                    help="leave out the planner's figure with subgoal chains (and the graph): a cheaper report")
    ap.add_argument("--no-quality", action="store_true",
                    help="leave out path quality against FMM's path and T / optimum (one FMM solve per query)")
    ap.add_argument("--maps", nargs="+", default=None,
                    help="maps to run (default: the suite); with --table-only, the maps to print")
    add_settings_arguments(ap, "queries", "robot_radius", queries=200)
    ap.add_argument("--evaluate", default=None, metavar="MODELS_DIR", help="load MODELS_DIR/MAP.pt, do not train")
    add_results_arguments(ap, "results/field_suite/NAME", writes="the summary and figure")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    out, write = results_folder(args, RESULTS / args.name, "field_suite", "the suite")
    args.config = str(Path(args.config).resolve()) if args.config else None
    args.evaluate = str(Path(args.evaluate).resolve()) if args.evaluate else None
    asked = list(args.maps) if args.maps else None
    args.maps = asked or list(SUITE)
    if not args.table_only:
        out.mkdir(parents=True, exist_ok=True)
    todo = [] if args.table_only else [m for m in args.maps if args.force or not (out / f"{m}.json").exists()]
    if todo:
        from fbnt_ompl.sweep.run import run_jobs

        files = {m: str(Path(m).resolve()) for m in todo if Path(m).is_file()}  # map files, as the driver finds them
        report_failures(run_jobs(functools.partial(_map_job, args, files), todo, args.jobs), todo)
    # the summary and the figure hold every map with results in the folder: a run over some maps adds its rows
    merged = tabled_maps(out, [] if args.table_only else args.maps)
    print(summary_text(args, out, asked if args.table_only and asked else merged))
    if write:
        write_text(out / "summary.md", summary_text(args, out, merged))
        plot(out, merged, out / "success_by_range.png")
    return 0


def tabled_maps(out: Path, ran: list[str]) -> list[str]:
    """The maps of a summary: every map with a report in ``out`` and those just run, the suite's order first."""
    return in_order({p.name[:-len(".json")] for p in out.glob("*.json")} | set(ran), SUITE)


def summary_text(args: argparse.Namespace, out: Path, maps: list[str]) -> str:
    """``summary.md``: the tables of ``maps`` from the reports in ``out``, with the machine and commit."""
    from fbnt_ompl.core.shipped import portable_path

    return with_machine(
        f"Field suite, variant `{args.name}`" + (f" (`{portable_path(args.config)}`)" if args.config else "")
        + f", {args.queries} seeded queries per map, robot radius {args.robot_radius} m\n\n"
        + "Planner's descent (eq. 9 + guard + one-sided fallback + boundary following + subgoal chains):\n\n"
        + success_table(out, maps) + "\n\nThe field's own descent (the same without subgoal chains):\n\n"
        + success_table(out, maps, "success_field") + "\n\nFailure kinds of the field's own descent:\n\n"
        + kinds_table(out, maps) + "\n\nPath quality against FMM's time-optimal path on the same queries "
        + "(queries both solved), and T / the optimal travel time:\n\n" + quality_table(out, maps)
        + "\n\nIssue 24's goals (planning time, part of goal 1, is measured by `benchmarks/fbnt_planner.py`):\n\n"
        + goals_table(out, maps))


if __name__ == "__main__":
    sys.exit(main())
