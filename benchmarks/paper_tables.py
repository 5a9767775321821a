"""The paper's comparisons: tables from the benchmark results the sweep specs make and from the field reports.

    fbnt-ompl sweep sweeps/paper_gibson.yaml && python benchmarks/paper_tables.py gibson
    fbnt-ompl sweep sweeps/paper_realworld.yaml && python benchmarks/paper_tables.py realworld
    python benchmarks/paper_tables.py ranges               # success by query range of the three fields
    python benchmarks/paper_tables.py ablation             # success and epoch time vs model size, three methods
    python benchmarks/paper_tables.py scaling  [--quick]   # training/planning time and memory vs map size

``--maps A B`` prints a table for some of its maps only.

The six planners of ``gibson`` and ``realworld``: the descent planner over three fields - FB-NTFields (``fbnt``:
the shipped ``models/<map>.pt``, default training), NTFields and P-NTFields (``ntfields``, ``pntfields``: one
network over the map, trained by the sweep for a CPU-time budget per map, ``TrainConfig.time_budget_s``: the same
compute for every map) - and RRTConnect, LazyPRM, FMM, 200 seeded queries per map through ``ompl.tools.Benchmark``
(the sweep writes ``benchmarks/results/<table>/<map>/``; these two tables only read it and name the sweep command
of any map that is missing). ``ranges`` and ``ablation`` read the field reports of ``benchmarks/field_suite.py``
(``results/methods/VARIANT/MAP.json``: T against FMM, and validator-judged success per query range of the raw
eq. 9 descent, of the planner's descent without subgoal chains and of the full planner), listing the command of
any that is missing. ``scaling`` trains and benchmarks generated plans itself (``--quick``: two small ones).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from fbnt_ompl.bench.machine import machine_line
from fbnt_ompl.bench.suite import parse_specs, training_key
from fbnt_ompl.bench.tables import md_head, md_row
from fbnt_ompl.cli.args import count
from fbnt_ompl.cli.commands import add_settings_arguments
from fbnt_ompl.core.maps import load_map
from fbnt_ompl.core.maps.registry import GIBSON_LIKE
from fbnt_ompl.core.queries import sample_queries
from fbnt_ompl.core.robot import ROBOT_RADIUS
from fbnt_ompl.ompl import set_log_level
from fbnt_ompl.ompl.registry import BASELINE_PLANNERS, DEFAULT_PLANNERS, FIELD_PLANNERS

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
METHODS_DIR = HERE / "results" / "methods"
SUITE_SCRIPT = "benchmarks/field_suite.py"
"""Run from the repository root (the commands below run there)."""

PLANNERS = parse_specs(",".join(FIELD_PLANNERS + BASELINE_PLANNERS))
"""The six planners of ``gibson`` and ``realworld``: the descent planner over each field, and the baselines."""
FIELD_METHODS = FIELD_PLANNERS
SHORT = {"fbnt": "fbnt", "ntfields": "ntf", "pntfields": "pntf"}
ABLATION_SIZES = {"fbnt": (18_000, 41_000, 68_000), "ntfields": (69_000, 270_000, 441_000),
                  "pntfields": (74_000, 282_000, 453_000)}
"""The paper's ablation sizes (parameters); the smallest NTFields and P-NTFields sizes are their defaults."""
DEFAULT_SIZE = {"ntfields": 69_000, "pntfields": 74_000}
LEVELS = (("success", "eq. 9 descent"), ("success_field", "+ guard, fallback, boundary following"),
          ("success_guarded", "+ subgoal chains (the planner)"))
"""The report's three success figures: the paper's descent, the planner's descent without chains, the planner."""


def train_cmd(map_spec: str, out: Path, extra: list[str]) -> list[str]:
    """The ``fbnt-ompl train`` command line that makes ``out``."""
    return [sys.executable, "-m", "fbnt_ompl.cli", "train", map_spec, "-o", str(out), "--no-progress", *extra]


def ensure_model(map_spec: str, out: Path, extra: list[str] = ()) -> tuple[Path, float]:
    """Train ``out`` with the project's CLI unless it exists; returns the path and the training seconds (from the
    checkpoint: the optimisation loop alone, without the report)."""
    if not out.exists():
        cmd = train_cmd(map_spec, out, list(extra))
        print("  $ " + " ".join(cmd[2:]), flush=True)
        subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    from fbnt_ompl.field.checkpoint import read_checkpoint

    info = read_checkpoint(out).get("extra", {})
    return out, float(info.get("train_s", info.get("report", {}).get("train_s", float("nan"))))


def variant(method: str, budget: float, parameters: int | None = None) -> str:
    """Folder name of a budget-trained field: ``ntf_b120``, ``pntf_b120_282000``, ``fbnt_b120_18000``."""
    name = f"{SHORT[method]}_b{budget:g}"
    return name if parameters is None or parameters == DEFAULT_SIZE.get(method) else f"{name}_{parameters}"


MISSING: list[str] = []
"""Commands that would make the reports a read-only table (``ranges``, ``ablation``) found missing."""


def _report(map_name: str, name: str, options: list[str], queries: int, train: bool) -> dict | None:
    """``results/methods/NAME/MAP.json``, made by ``field_suite.py --name NAME OPTIONS`` when missing (the command
    printed), or None with the command kept in :data:`MISSING` when ``train`` is False."""
    out = METHODS_DIR / name
    if not (out / f"{map_name}.json").exists():
        cmd = [sys.executable, SUITE_SCRIPT, "--name", name, "--out", str(out.relative_to(ROOT)), *options,
               "--queries", str(queries), "--maps", map_name, "--jobs", "1"]
        if not train:
            MISSING.append(" ".join(["python", *cmd[1:]]))
            return None
        print("  $ " + " ".join(cmd[1:]), flush=True)
        subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return json.loads((out / f"{map_name}.json").read_text())


def ensure_report(map_name: str, method: str, budget: float, queries: int, parameters: int | None = None,
                  train: bool = True, chains: bool = True) -> dict | None:
    """The report of ``map_name``'s field of ``method`` trained for ``budget`` CPU seconds (see :func:`_report`);
    ``chains`` False makes one without the planner's figure (``field_suite.py --no-chains``)."""
    options = ["--method", method, "--time-budget", f"{budget:g}"]
    options += ["--parameters", str(parameters)] if parameters is not None else []
    options += [] if chains else ["--no-chains"]
    return _report(map_name, variant(method, budget, parameters), options, queries, train)


def default_report(map_name: str, queries: int, train: bool = True) -> dict | None:
    """The report of the shipped FB-NTFields field of ``map_name`` (``field_suite.py --evaluate models``)."""
    return _report(map_name, "fbnt_default", ["--evaluate", "models"], queries, train)


def bench_map(world, models: dict, n_queries: int, time_limit: float, out: Path, seed: int, specs=PLANNERS) -> dict:
    """Run ``specs`` on seeded queries; returns the summary (the scaling table)."""
    from fbnt_ompl.bench.suite import run_suite

    queries = sample_queries(world, ROBOT_RADIUS, n_queries, seed=seed)
    return run_suite(world, ROBOT_RADIUS, specs, queries, time_limit, str(out), seed=seed,
                     model_path=[str(p) for p, _ in models.values()], progress=False)["summary"]


def row(name: str, summary: dict) -> str:
    """One markdown row: success, time mean/std, length mean/std per planner."""
    cells = []
    for spec in PLANNERS:
        s = summary["planners"][spec.key]
        t, ln = s["time"], s["length"]
        tm = "-" if t["mean"] is None else f"{t['mean']:.3f}±{t['std']:.3f}"
        lm = "-" if ln["mean"] is None else f"{ln['mean']:.2f}±{ln['std']:.2f}"
        cells.append(f"{100 * s['success_rate']:.1f}% / {tm} / {lm}")
    return md_row([name, *cells])


def header() -> str:
    return (md_head(["map", *(spec.key for spec in PLANNERS)])
            + "\n(each cell: success / planning time mean±std [s] / path length mean±std [m])")


SWEEPS = {"gibson": "sweeps/paper_gibson.yaml", "realworld": "sweeps/paper_realworld.yaml"}
"""The sweep spec that makes each benchmark table's results (``fbnt-ompl sweep SPEC``)."""
def sweep_table(maps: list[str], args, label: str) -> None:
    """The six-planner table of ``results/LABEL/MAP/summary.json``, which the sweep ``SWEEPS[label]`` writes
    (maps whose results are missing are listed with the command that makes them)."""
    out = HERE / "results" / label
    found = []
    for name in maps:
        path = out / name / "summary.json"
        if path.exists():
            found.append((name, json.loads(path.read_text())))
        else:
            MISSING.append(f"fbnt-ompl sweep {SWEEPS[label]} --maps {name}")
    print(f"results of 'fbnt-ompl sweep {SWEEPS[label]}' (fbnt = models/MAP.pt, default training; ntfields, "
          "pntfields trained by the sweep for a CPU-time budget)")
    if found:
        c = found[0][1]["config"]
        print(f"table {label}: {c['n_queries']} queries per map, time limit {c['time_limit']:g} s, seed {c['seed']}")
    print(header())
    summaries = []
    for name, summary in found:
        summaries.append(summary)
        extra = summary.get("extra", {})
        train = ", ".join(f"{SHORT[m]} {extra[training_key(m)]:.0f} s" for m in FIELD_METHODS
                          if training_key(m) in extra)
        world = load_map(name)
        print(row(f"{name} ({world.free_area:.0f} m^2; train {train})", summary), flush=True)
    if summaries:
        pooled_ranges(summaries)
    _print_missing()


def pooled_ranges(summaries: list[dict]) -> None:
    """Success per geodesic-length bin of every planner, summed over the benchmarks' ``by_range``."""
    keys = [spec.key for spec in PLANNERS]
    first = summaries[0]["by_range"][keys[0]]
    print(f"\nsuccess by geodesic length (FMM from the start), pooled over {len(summaries)} maps:\n")
    print(md_head(["planner", *(f"{r['bin']} m" for r in first), "overall"]))
    for k in keys:
        solved = np.zeros(len(first), int)
        n = np.zeros(len(first), int)
        for s in summaries:
            for i, r in enumerate(s["by_range"][k]):
                solved[i] += r["solved"]
                n[i] += r["queries"]
        print(md_row([k, *(_pct(a, b) for a, b in zip(solved, n)), f"**{_pct(solved.sum(), n.sum())}**"]))


def _pooled(reports: list[dict], key: str) -> tuple[list[tuple[int, int]], tuple[int, int]]:
    """(solved, queries) per range bin and overall, summed over ``reports``' success figure ``key``."""
    bins = None
    total = [0, 0]
    for rep in reports:
        s = rep[key]
        rows = [(round((r["success"] or 0.0) * r["queries"]), r["queries"]) for r in s["by_range"]]
        bins = rows if bins is None else [(a + c, b + d) for (a, b), (c, d) in zip(bins, rows)]
        total[0] += s["solved"]
        total[1] += s["queries"]
    return bins or [], tuple(total)


def epoch_seconds(rep: dict) -> float:
    """Seconds per training epoch of a report's field: CPU seconds of the training process per epoch of the map's
    pairs where the report has them (other jobs on the cores do not inflate it), else wall seconds: the pairs per
    epoch over the training throughput (for a shipped checkpoint, the throughput its training report recorded)."""
    if rep.get("cpu_s") and rep.get("steps"):
        pairs = rep["steps"] * rep["config"]["train"]["batch_size"]
        return rep["cpu_s"] * rep["pairs_per_epoch"] / pairs
    pps = rep.get("pairs_per_s")
    if pps is None:
        from fbnt_ompl.field.checkpoint import read_checkpoint

        pps = read_checkpoint(ROOT / "models" / f"{rep['map']}.pt")["extra"].get("report", {}).get("pairs_per_s")
    return rep["pairs_per_epoch"] / pps if pps else float("nan")


def _pct(solved: int, n: int) -> str:
    return f"{100 * solved / n:.1f} % ({n})" if n else "-"


def _print_missing() -> None:
    if MISSING:
        print(f"\n{len(MISSING)} results missing (their cells are '-' or their rows absent; they are left out of "
              "pooled figures); make them with:\n" + "\n".join(f"    {c}" for c in dict.fromkeys(MISSING)))


def line_of_sight(map_name: str, n_queries: int, seed: int, lengths: list[float]) -> dict:
    """The reference level: the straight segment of each seeded query judged by the validator, as a report's
    success figure (``by_range`` over the report's geodesic ``lengths``)."""
    from fbnt_ompl.evaluate.report import by_range
    from fbnt_ompl.core.validate import Validator

    world = load_map(map_name)
    v = Validator(world, ROBOT_RADIUS)
    q = sample_queries(world, ROBOT_RADIUS, n_queries, seed=seed, collision=v.collision)
    d = world.dim
    ok = np.array([v(np.stack([a[:d], a[d:]]), a[:d], a[d:]).valid for a in q])
    return {"success": float(ok.mean()), "solved": int(ok.sum()), "queries": len(ok),
            "by_range": by_range(ok, np.asarray(lengths, float))}


def ranges(args) -> None:
    """Success per query range (FMM geodesic from the start) of each field, pooled over the table's maps, at the
    three levels of the report; then per map. FB-NTFields twice: default training and the same budget. Reads the
    reports only (missing ones are listed with the command that makes them)."""
    from fbnt_ompl.evaluate.report import RANGE_BINS, bin_label

    groups = {"Gibson-like": list(GIBSON_LIKE), "real-world": ["depot", "willow_garage"]}
    if args.maps:
        groups = {"selected": args.maps}
    bins = [bin_label(lo, hi) for lo, hi in zip(RANGE_BINS[:-1], RANGE_BINS[1:])]
    for group, maps in groups.items():
        budget = args.budget if group != "real-world" else args.realworld_budget
        fields = [("fbnt (default training)", lambda m: default_report(m, args.queries, train=False))]
        fields += [(f"{meth} ({budget:g} s)", lambda m, meth=meth: ensure_report(m, meth, budget, args.queries,
                                                                                 train=False))
                   for meth in FIELD_METHODS]
        reports = {label: [get(m) for m in maps] for label, get in fields}
        some = [next((reports[label][i] for label, _ in fields if reports[label][i] is not None), None)
                for i in range(len(maps))]
        sight_of = {m: line_of_sight(m, args.queries, args.seed, r["geodesic_m"]) for m, r in zip(maps, some) if r}
        sight = list(sight_of.values())
        print(f"\n{group} maps ({', '.join(maps)}), {args.queries} queries each, pooled over the maps "
              "(training [s]: mean wall seconds per map):\n")
        print(md_head(["field", "level", *(f"{b} m" for b in bins), "overall", "maps", "T vs FMM median",
                       "training [s]", "s per epoch"]))
        if sight:
            per_bin, total = _pooled([{"s": s} for s in sight], "s")
            print(md_row(["straight segment (reference)", "line of sight", *(_pct(*b) for b in per_bin),
                          f"**{_pct(*total)}**", len(sight), "-", "-", "-"]))
        for label, reps in reports.items():
            have = [r for r in reps if r is not None]
            if not have:
                print(f"| {label} | not run |" + " |" * (len(bins) + 4))
                continue
            fmm = np.median([r["fmm_relative_error"]["median"] for r in have])
            train = np.mean([r["train_s"] for r in have])
            epoch = np.mean([epoch_seconds(r) for r in have])
            for key, level in LEVELS:
                per_bin, total = _pooled(have, key)
                print(md_row([label, level, *(_pct(*b) for b in per_bin), f"**{_pct(*total)}**", len(have),
                              f"{fmm:.3f}", f"{train:.0f}", f"{epoch:.2f}"]))
        print("\nper map, overall success [%]: eq. 9 descent / + guard, fallback, boundary following / + subgoal "
              "chains (the planner):\n\n" + md_head(["map", "line of sight", *(label for label, _ in fields)]))
        for i, m in enumerate(maps):
            cells = ["-" if reports[label][i] is None else
                     "/".join(f"{100 * reports[label][i][key]['success']:.0f}" for key, _ in LEVELS)
                     for label, _ in fields]
            los = f"{100 * sight_of[m]['success']:.0f}" if m in sight_of else "-"
            print(md_row([m, los, *cells]))
    _print_missing()


def ablation(args) -> None:
    """Success rate (the eq. 9 descent and the planner's descent without chains) and epoch time against model size
    for the three methods, at the paper's sizes, every field trained for the same budget. Reads the reports only
    (see :func:`ranges`; those made for this table leave the chains out: ``field_suite.py --no-chains``)."""
    maps = args.maps or (["aloha"] if args.quick else ["aloha", "hercules", "calavo"])
    print(f"every field trained for {args.budget:g} CPU s on one core; ET = CPU seconds per epoch of the map's "
          f"pairs; SR on {args.queries} seeded queries, validator-judged, [%]: eq. 9 descent "
          "/ + guard, fallback, boundary following (the planner's descent without subgoal chains)\n")
    print(md_head(["model", "parameters", *(f"{m} {what}" for m in maps for what in ("SR [%]", "ET [s]"))]))
    for method in FIELD_METHODS:
        for size in ABLATION_SIZES[method]:
            reps = [ensure_report(m, method, args.budget, args.queries, size, train=False,
                                  chains=size == DEFAULT_SIZE.get(method)) for m in maps]
            params = "/".join(f"{r['parameters'] / 1000:.0f}k" for r in reps if r is not None) or "-"
            cells = []
            for r in reps:
                if r is None:
                    cells += ["-", "-"]
                    continue
                cells += ["/".join(f"{100 * r[key]['success']:.1f}" for key, _ in LEVELS[:2]), f"{epoch_seconds(r):.2f}"]
            print(md_row([f"{SHORT[method]}_{size // 1000}k", params, *cells]), flush=True)
    _print_missing()


def scaling(args) -> None:
    """Training time, planning time and memory of fbnt, FMM and RRTConnect as the map grows."""
    from fbnt_ompl.core.maps.floorplan import FloorPlanConfig, generate_floorplan
    from fbnt_ompl.core.maps.ros import save_ros_map

    areas = args.areas or ([100, 300] if args.quick else [100, 250, 500, 1000, 2000])
    out = HERE / "results" / "scaling"
    rows = []
    print(md_head(["free area [m^2]", "train [s]", "fbnt params", "fbnt model [MB]", "FMM grid [MB]", "fbnt success",
                   "fbnt median* [s]", "fmm median* [s]", "rrtconnect median* [s]"]))
    for area in areas:
        cfg = FloorPlanConfig(target_area=float(area), rooms=max(2, area // 15), corridor=area >= 250, seed=area)
        world = generate_floorplan(cfg, name=f"plan{area}")
        yaml_path = out / f"plan{area}.yaml"
        save_ros_map(world, yaml_path)
        world = load_map(str(yaml_path))
        model, train_s = ensure_model(str(yaml_path), out / f"plan{area}.pt", args.train_args)
        s = bench_map(world, {"fbnt": (model, train_s)}, args.queries, args.time_limit, out / f"plan{area}", args.seed,
                      specs=parse_specs(DEFAULT_PLANNERS))
        from fbnt_ompl.field.checkpoint import load_field

        n_params = load_field(model, world, ROBOT_RADIUS).n_params()
        grid_mb = world.planning_grid(ROBOT_RADIUS).occupied.size * 8 * 3 / 1e6  # speed, time and gradient grids (float64)
        med = {k: s["planners"][k]["time"]["median"] for k in ("fbnt", "fmm", "rrtconnect")}
        rows.append((world.free_area, train_s, n_params, med))
        print(md_row([f"{world.free_area:.0f}", f"{train_s:.0f}", n_params, f"{n_params * 4 / 1e6:.3f}", f"{grid_mb:.1f}",
                      f"{100 * s['planners']['fbnt']['success_rate']:.0f}%",
                      *("-" if v is None else f"{v:.3f}" for v in med.values())]), flush=True)
    _scaling_plot(rows, out / "scaling.png")
    print("* planning-time medians over each planner's successful (validated) runs")
    print(f"plot: {out / 'scaling.png'}")


def _scaling_plot(rows, path: Path) -> None:
    from fbnt_ompl.core.plot import plt, save_figure

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    area = [r[0] for r in rows]
    ax[0].loglog(area, [r[1] for r in rows], "o-", label="fbnt training")
    ax[0].set_xlabel("free area [m^2]")
    ax[0].set_ylabel("seconds")
    ax[0].legend()
    for k in ("fbnt", "fmm", "rrtconnect"):
        ax[1].loglog(area, [r[3][k] or np.nan for r in rows], "o-", label=k)
    ax[1].set_xlabel("free area [m^2]")
    ax[1].set_ylabel("median planning time [s]")
    ax[1].legend()
    save_figure(fig, path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("table", choices=["gibson", "realworld", "ranges", "ablation", "scaling"])
    ap.add_argument("--quick", action="store_true", help="fewer queries and maps: minutes, not hours")
    ap.add_argument("--queries", type=count("number of queries"), default=None,
                    help="seeded queries per map (default 200; 20 with --quick)")
    add_settings_arguments(ap, "time_limit", "seed")
    ap.add_argument("--train-args", default="", help="extra arguments for 'fbnt-ompl train', e.g. '--epochs 20'")
    ap.add_argument("--maps", nargs="+", default=None, help="only these maps (gibson, realworld, ranges, ablation)")
    ap.add_argument("--budget", type=float, default=None,
                    help="training seconds of the budget-trained fields (default 120; realworld 300)")
    ap.add_argument("--realworld-budget", type=float, default=300.0, help="ranges: the real-world maps' budget")
    ap.add_argument("--areas", nargs="+", type=int, default=None, help="scaling: only these free areas [m^2]")
    args = ap.parse_args()
    args.train_args = args.train_args.split()
    if args.budget is None:
        args.budget = 300.0 if args.table == "realworld" else 120.0
    if args.queries is None:
        args.queries = 20 if args.quick else 200
    set_log_level("error")
    print(machine_line())
    if args.table not in SWEEPS:  # the sweep's tables say what their results were made with
        print(f"table {args.table}, {args.queries} queries per map, time limit {args.time_limit} s, seed {args.seed}"
              + (" (quick)" if args.quick else ""))
    if args.table == "gibson":
        sweep_table(args.maps or list(GIBSON_LIKE), args, "gibson")
    elif args.table == "realworld":
        sweep_table(args.maps or ["willow_garage", "depot"], args, "realworld")
    elif args.table == "ranges":
        ranges(args)
    elif args.table == "ablation":
        ablation(args)
    else:
        scaling(args)


if __name__ == "__main__":
    main()
