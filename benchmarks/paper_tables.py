"""The paper's comparisons, reproduced through ``fbnt-ompl bench`` (ompl.tools.Benchmark).

    python benchmarks/paper_tables.py gibson   [--quick]   # ten Gibson-like maps, 200 queries each
    python benchmarks/paper_tables.py realworld [--quick]  # Willow Garage and the depot
    python benchmarks/paper_tables.py ablation [--quick]   # success and epoch time vs model size
    python benchmarks/paper_tables.py scaling  [--quick]   # training/planning time and memory vs map size

``--maps A B`` runs a table on some of its maps only (e.g. two processes, one per core).

Models come from the project's own ``fbnt-ompl train`` (run here when ``models/<map>.pt`` is missing,
with the command printed). ``--quick`` uses fewer queries, maps and epochs so each table finishes in
minutes; results go to ``benchmarks/results/<table>/`` and the table is printed as markdown.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

from fbnt_ompl._ompl import set_log_level
from fbnt_ompl.bench.machine import machine_line
from fbnt_ompl.bench.suite import parse_specs
from fbnt_ompl.maps import load_map
from fbnt_ompl.maps.registry import GIBSON_LIKE
from fbnt_ompl.queries import sample_queries

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

PLANNERS = parse_specs("fbnt,rrtconnect,lazyprm,fmm")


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


def bench_map(world, model: Path, n_queries: int, time_limit: float, out: Path, seed: int) -> dict:
    """Run the four planners on seeded queries; returns the summary."""
    from fbnt_ompl.bench.suite import run_suite

    queries = sample_queries(world, 0.2, n_queries, seed=seed)
    return run_suite(world, 0.2, PLANNERS, queries, time_limit, str(out), seed=seed, model_path=str(model),
                     progress=False)["summary"]


def row(name: str, summary: dict) -> str:
    """One markdown row: success, time mean/std, length mean/std per planner."""
    cells = []
    for key, _ in PLANNERS:
        s = summary["planners"][key]
        t, ln = s["time"], s["length"]
        tm = "-" if t["mean"] is None else f"{t['mean']:.3f}±{t['std']:.3f}"
        lm = "-" if ln["mean"] is None else f"{ln['mean']:.2f}±{ln['std']:.2f}"
        cells.append(f"{100 * s['success_rate']:.0f}% / {tm} / {lm}")
    return f"| {name} | " + " | ".join(cells) + " |"


def header() -> str:
    names = " | ".join(k for k, _ in PLANNERS)
    return f"| map | {names} |\n|---|" + "---|" * len(PLANNERS) + \
        "\n(each cell: success / planning time mean±std [s] / path length mean±std [m])"


def table(maps: list[str], args, label: str) -> None:
    out = HERE / "results" / label
    print(header())
    for name in maps:
        world = load_map(name)
        model, train_s = ensure_model(name, ROOT / "models" / f"{name}.pt", args.train_args)
        summary = bench_map(world, model, args.queries, args.time_limit, out / name, args.seed)
        print(row(f"{name} ({world.free_area:.0f} m^2, train {train_s:.0f} s)", summary), flush=True)


def ablation(args) -> None:
    """Success rate and epoch time against model size (about 18k, 41k, 68k parameters)."""
    from fbnt_ompl.field.checkpoint import load_field
    from fbnt_ompl.field.config import FieldConfig
    from fbnt_ompl.field.decomposition import Decomposition
    from fbnt_ompl.field.descent import DEFAULT_GUARD
    from fbnt_ompl.field.report import success_rate

    maps = args.maps or (["aloha"] if args.quick else ["aloha", "hercules", "calavo"])
    out = HERE / "results" / "ablation"
    print("| map | size | parameters | epoch time [s] | success (validated; guarded descent with fallback) |\n"
          "|---|---|---|---|---|")
    for name in maps:
        world = load_map(name)
        cfg = FieldConfig()
        n_sub = Decomposition.build(world, cfg.decomposition).n_sub
        per_width = lambda h: n_sub * (h * h + (2 * cfg.model.fourier_features + 2 + cfg.model.embedding) * h  # noqa: E731
                                       + cfg.model.embedding)
        sizes = {}
        for label, target in (("18k", 18_000), ("41k", 41_000), ("68k", 68_000)):
            h = min(range(2, 200), key=lambda w: abs(per_width(w) - target))  # two hidden layers of width h
            sizes[label] = ["--hidden", f"{h},{h}"]
        for label, extra in sizes.items():
            path, train_s = ensure_model(name, out / f"{name}_{label}.pt", extra + args.train_args)
            model = load_field(path, world, 0.2)
            epochs = max(1, int(model.meta["extra"].get("epochs", 1)))
            sr = success_rate(model, world, n=args.queries, seed=args.seed, guard=DEFAULT_GUARD, fallback=True)
            print(f"| {name} | {label} | {model.n_params()} | {train_s / epochs:.2f} | {100 * sr['success']:.0f}% |",
                  flush=True)


def scaling(args) -> None:
    """Training time, planning time and memory of fbnt, FMM and RRTConnect as the map grows."""
    from fbnt_ompl.maps.floorplan import FloorPlanConfig, generate_floorplan
    from fbnt_ompl.maps.ros import save_ros_map

    areas = args.areas or ([100, 300] if args.quick else [100, 250, 500, 1000, 2000])
    out = HERE / "results" / "scaling"
    rows = []
    print("| free area [m^2] | train [s] | fbnt params | fbnt model [MB] | FMM grid [MB] | fbnt success | "
          "fbnt median* [s] | fmm median* [s] | rrtconnect median* [s] |\n|---|---|---|---|---|---|---|---|---|")
    for area in areas:
        cfg = FloorPlanConfig(target_area=float(area), rooms=max(2, area // 15), corridor=area >= 250, seed=area)
        world = generate_floorplan(cfg, name=f"plan{area}")
        yaml_path = out / f"plan{area}.yaml"
        save_ros_map(world, yaml_path)
        world = load_map(str(yaml_path))
        model, train_s = ensure_model(str(yaml_path), out / f"plan{area}.pt", args.train_args)
        s = bench_map(world, model, args.queries, args.time_limit, out / f"plan{area}", args.seed)
        from fbnt_ompl.field.checkpoint import load_field

        n_params = load_field(model, world, 0.2).n_params()
        grid_mb = world.planning_grid(0.2).occupied.size * 8 * 3 / 1e6  # speed, time and gradient grids (float64)
        med = {k: s["planners"][k]["time"]["median"] for k in ("fbnt", "fmm", "rrtconnect")}
        rows.append((world.free_area, train_s, n_params, med))
        print(f"| {world.free_area:.0f} | {train_s:.0f} | {n_params} | {n_params * 4 / 1e6:.3f} | {grid_mb:.1f} | "
              f"{100 * s['planners']['fbnt']['success_rate']:.0f}% | "
              + " | ".join("-" if v is None else f"{v:.3f}" for v in med.values()) + " |", flush=True)
    _scaling_plot(rows, out / "scaling.png")
    print("* planning-time medians over each planner's successful (validated) runs")
    print(f"plot: {out / 'scaling.png'}")


def _scaling_plot(rows, path: Path) -> None:
    from fbnt_ompl.plot import plt, save_figure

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
    ap = argparse.ArgumentParser()
    ap.add_argument("table", choices=["gibson", "realworld", "ablation", "scaling"])
    ap.add_argument("--quick", action="store_true", help="fewer queries and maps: minutes, not hours")
    ap.add_argument("--queries", type=int, default=None)
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--train-args", default="", help="extra arguments for 'fbnt-ompl train', e.g. '--epochs 20'")
    ap.add_argument("--maps", nargs="+", default=None, help="only these maps (gibson, realworld, ablation)")
    ap.add_argument("--areas", nargs="+", type=int, default=None, help="scaling: only these free areas [m^2]")
    args = ap.parse_args()
    args.train_args = args.train_args.split()
    if args.queries is None:
        args.queries = 20 if args.quick else 200
    set_log_level("error")
    print(machine_line())
    print(f"table {args.table}, {args.queries} queries per map, time limit {args.time_limit} s, seed {args.seed}"
          + (" (quick)" if args.quick else ""))
    if args.table == "gibson":
        table(args.maps or list(GIBSON_LIKE[:2] if args.quick else GIBSON_LIKE), args, "gibson")
    elif args.table == "realworld":
        table(args.maps or (["depot"] if args.quick else ["willow_garage", "depot"]), args, "realworld")
    elif args.table == "ablation":
        ablation(args)
    else:
        scaling(args)


if __name__ == "__main__":
    main()
