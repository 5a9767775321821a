"""Query speed of the learned planner against grid A* on the development suite, in one process per map.

    python benchmarks/query_speed.py                                  # every suite map, 100 queries each
    python benchmarks/query_speed.py --maps small_house depot --queries 50 --stride 1 4

Per map: the fbnt planner with the shipped checkpoint ``models/MAP.pt`` and its default settings (``--stride``: one
fbnt variant per given descent stride, :attr:`~fbnt_ompl.descent.options.DescentOptions.stride`) and ``gridastar``
(python-tcod's compiled A* on the planning grid under the same TSDF speed), each through its own OMPL SimpleSetup
(:class:`~fbnt_ompl.ompl.session.PlanSession`), set up and warmed once, then the same seeded queries planner after
planner per query, so that the machine's noise meets every planner alike. Every path is judged by the validator.

Printed per map and planner: validated success, median and p90 planning time, the ratio of the medians to grid A*'s,
the travel time of the paths against FMM's time-optimal path on the same queries (median, p90;
:func:`~fbnt_ompl.evaluate.quality.path_quality`) and their minimum clearance against FMM's path's (median ratio).
For each fbnt variant, where its planning time goes, from a second pass over the same queries with timers around
the pieces (exclusive shares of the summed planning time): the field's descent (``FastField.descend``), the
refinement (``PathRefiner.refine``), the simplification (``rdp``), the motion checks (``check_polyline``, and
``invalid_stretches`` where a path fails) and the rest (subgoal chains' bookkeeping, OMPL, Python), and the share of
the refinements that end without the elastic band (:attr:`~fbnt_ompl.descent.refine.PathRefiner.bound_slack`). Then the
start-up: wall seconds of ``fbnt-ompl plan MAP --planner fbnt --model MAP --queries 1`` as a new process (least of
``--startup-runs``; 0 skips it), with the checkpoint's numpy copy in the cache (as ``train`` or a first read leaves it:
no torch), and once with an empty cache (the first read: torch's import, the copy written).

The figures of each map go to ``OUT/MAP.json`` (``benchmarks/results/query_speed/`` unless ``--out``); the table of
every map with figures in ``OUT`` (a run over some maps replaces their rows and keeps the others') to stdout and,
with the machine and commit, to ``OUT/summary.md``. Each map's JSON names the commit it ran at.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from field_suite import SUITE  # the development suite, declared once (benchmarks/field_suite.py)

from fbnt_ompl.bench.tables import in_order, md_head, md_row, write_text
from fbnt_ompl.cli.commands import add_settings_arguments

RESULTS = Path(__file__).resolve().parent / "results" / "query_speed"
PIECES = ("descent", "refinement", "simplification", "motion checks")
"""Where an fbnt query's time goes (the pieces timed; the rest is what is left of the planning time)."""


class PieceTimer:
    """Exclusive seconds per piece of wrapped functions (a piece called inside another counts for itself only)."""

    def __init__(self):
        self.seconds = dict.fromkeys(PIECES, 0.0)
        self._stack: list[list] = []  # [piece, start, seconds of nested pieces]
        self.refinements = 0
        """Calls of ``PathRefiner.refine``."""
        self.banded = 0
        """Of them, those that ran the elastic band (``PathRefiner.relax``) at least once."""
        self._band_seen = False

    def wrap(self, piece: str, fn):
        @functools.wraps(fn)
        def timed(*args, **kwargs):
            self._stack.append([piece, time.perf_counter(), 0.0])
            try:
                return fn(*args, **kwargs)
            finally:
                name, t0, nested = self._stack.pop()
                spent = time.perf_counter() - t0
                self.seconds[name] += spent - nested
                if self._stack:
                    self._stack[-1][2] += spent
        return timed


def patch_pieces(timer: PieceTimer) -> list:
    """Wrap the pieces of :data:`PIECES` where the fbnt planner calls them, and count the refinements that run the
    elastic band; returns what :func:`unpatch` restores."""
    from fbnt_ompl.descent.refine import PathRefiner
    from fbnt_ompl.field.kernels.fbnt import FastField
    from fbnt_ompl.ompl.planners import fbnt as planner_module
    from fbnt_ompl.ompl.setup import DiscMotionValidator

    saved = [(PathRefiner, "relax", PathRefiner.relax), (PathRefiner, "refine", PathRefiner.refine)]
    relax, refine = PathRefiner.relax, PathRefiner.refine

    def counted_relax(self, *args, **kwargs):
        timer._band_seen = True
        return relax(self, *args, **kwargs)

    def counted_refine(self, *args, **kwargs):
        timer._band_seen = False
        try:
            return refine(self, *args, **kwargs)
        finally:
            timer.refinements += 1
            timer.banded += int(timer._band_seen)

    PathRefiner.relax, PathRefiner.refine = counted_relax, counted_refine
    for owner, name, piece in ((FastField, "descend", "descent"), (PathRefiner, "refine", "refinement"),
                               (planner_module, "rdp", "simplification"),
                               (planner_module, "invalid_stretches", "motion checks"),
                               (DiscMotionValidator, "check_polyline", "motion checks")):
        original = getattr(owner, name)
        saved.append((owner, name, original))
        setattr(owner, name, timer.wrap(piece, original))
    return saved


def unpatch(saved: list) -> None:
    for owner, name, original in reversed(saved):  # the first wrapped last restored: the originals come back
        setattr(owner, name, original)


def solve_summary(recs: list) -> tuple[dict, np.ndarray]:
    """Validated success, median and p90 planning time in ms of ``PlanSession.solve`` records, and which of them are
    validated exact solutions ``[n]``."""
    times = np.array([r["time_s"] for r in recs])
    ok = np.array([bool(r["valid"]) and r["status"] == "exact" for r in recs])
    return {"success": float(ok.mean()), "median_ms": 1e3 * float(np.median(times)),
            "p90_ms": 1e3 * float(np.percentile(times, 90))}, ok


def startup_seconds(map_name: str, runs: int, cold: bool = False) -> float | None:
    """Least wall seconds of ``fbnt-ompl plan MAP --planner fbnt --model MAP --queries 1`` as a new process; with
    ``cold``, each with an empty cache of checkpoints' numpy copies (it reads the checkpoint with torch)."""
    from fbnt_ompl.field.checkpoint import CACHE_ENV

    best = None
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as empty:
            env = {**os.environ, CACHE_ENV: empty} if cold else None
            t0 = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "fbnt_ompl.cli", "plan", map_name, "--planner", "fbnt",
                                   "--model", map_name, "--queries", "1"], capture_output=True, text=True, env=env)
            wall = time.perf_counter() - t0
        if done.returncode != 0:
            print(f"{map_name}: start-up run failed: {done.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
            return None
        best = wall if best is None else min(best, wall)
    return best


def run_map(args, map_name: str) -> dict:
    """Every planner on the map's queries (see the module docstring); the map's figures."""
    from fbnt_ompl.core.maps import load_map
    from fbnt_ompl.core.queries import sample_queries
    from fbnt_ompl.core.shipped import data_dir
    from fbnt_ompl.evaluate.quality import Reference, path_quality
    from fbnt_ompl.field.config import SpeedConfig
    from fbnt_ompl.ompl import set_log_level
    from fbnt_ompl.ompl.session import PlanSession

    set_log_level("error")
    world = load_map(map_name)
    d = world.dim
    queries = sample_queries(world, args.robot_radius, args.queries, seed=args.seed)
    model = data_dir("models") / f"{map_name}.pt"
    variants = {f"fbnt (stride {s:g})" if len(args.stride) > 1 else "fbnt": s for s in args.stride}
    sessions = {name: PlanSession(world, args.robot_radius, "fbnt", seed=args.seed, model=str(model), stride=s)
                for name, s in variants.items()}
    sessions["gridastar"] = PlanSession(world, args.robot_radius, "gridastar", seed=args.seed)
    for s in sessions.values():  # set-up and warm-up: the subgoal graph, the costmap, compiled code
        s.solve(queries[0, :d], queries[0, d:], args.time_limit)
    records = {name: [] for name in sessions}
    for q in queries:
        for name, s in sessions.items():
            records[name].append(s.solve(q[:d], q[d:], args.time_limit))
    shares = {}
    for name in variants:
        timer = PieceTimer()
        saved = patch_pieces(timer)
        try:
            total = sum(sessions[name].solve(q[:d], q[d:], args.time_limit)["time_s"] for q in queries)
        finally:
            unpatch(saved)
        shares[name] = {p: timer.seconds[p] / max(total, 1e-12) for p in PIECES}
        shares[name]["rest"] = 1.0 - sum(shares[name].values())
        shares[name]["band_skipped"] = 1.0 - timer.banded / timer.refinements if timer.refinements else None
    ref = Reference.build(world, args.robot_radius, SpeedConfig(), queries) if args.quality else None
    out = {"map": map_name, "queries": len(queries), "robot_radius": args.robot_radius, "planners": {}}
    for name, recs in records.items():
        row, ok = solve_summary(recs)
        if ref is not None:
            q = path_quality(world, args.robot_radius, SpeedConfig(), [r["path"] for r in recs], ok, ref)
            row.update(time_ratio=q["time_ratio"], clearance_ratio=q["clearance"]["ratio"])
        if name in shares:
            row["shares"] = shares[name]
        out["planners"][name] = row
    astar = out["planners"]["gridastar"]["median_ms"]
    for row in out["planners"].values():
        row["vs_gridastar"] = row["median_ms"] / astar
    out["startup_s"] = startup_seconds(map_name, args.startup_runs) if args.startup_runs else None
    out["startup_cold_s"] = startup_seconds(map_name, 1, cold=True) if args.startup_runs else None
    return out


def _f(v, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def table(results: list[dict]) -> str:
    lines = [md_head(("map", "planner", "success", "median [ms]", "p90 [ms]", "median / grid A*'s",
                      "travel time / FMM path (median, p90)", "clearance / FMM path's",
                      "descent, refinement, simplification, checks, rest", "refinements without the band",
                      "start-up [s]", "start-up, first read [s]"))]
    for res in results:
        for name, row in res["planners"].items():
            tr = row.get("time_ratio") or {}
            sh = row.get("shares")
            lines.append(md_row((
                res["map"], name, f"{row['success']:.1%}", f"{row['median_ms']:.1f}", f"{row['p90_ms']:.1f}",
                f"{row['vs_gridastar']:.2f}x", f"{_f(tr.get('median'), '.3f')}, {_f(tr.get('p90'), '.3f')}",
                _f(row.get("clearance_ratio"), ".2f"),
                " / ".join(f"{100 * sh[p]:.0f} %" for p in (*PIECES, "rest")) if sh else "-",
                _f(100 * sh["band_skipped"], ".0f") + " %" if sh and sh.get("band_skipped") is not None else "-",
                _f(res["startup_s"], ".2f") if name.startswith("fbnt") else "-",
                _f(res.get("startup_cold_s"), ".2f") if name.startswith("fbnt") else "-")))
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", nargs="+", default=list(SUITE), help="maps (default: the development suite)")
    add_settings_arguments(ap, "queries", "robot_radius", "time_limit", "seed", queries=100)
    ap.add_argument("--stride", nargs="+", type=float, default=[None],
                    help="fbnt descent strides to compare (default: the planner's)")
    ap.add_argument("--no-quality", dest="quality", action="store_false",
                    help="leave out the travel time against FMM's path (one FMM solve per query)")
    ap.add_argument("--startup-runs", type=int, default=2, help="start-up processes per map (0: skip)")
    ap.add_argument("--out", type=Path, default=RESULTS, help=f"results folder (default {RESULTS})")
    args = ap.parse_args()
    if args.stride == [None]:
        from fbnt_ompl.descent.options import DescentOptions

        args.stride = [DescentOptions().stride]
    from fbnt_ompl.bench.machine import machine_line

    args.out.mkdir(parents=True, exist_ok=True)
    for m in args.maps:
        res = run_map(args, m)
        res["command"] = "python benchmarks/query_speed.py " + " ".join(sys.argv[1:])
        res["machine"] = machine_line()
        write_text(args.out / f"{m}.json", json.dumps(res, indent=1) + "\n")
        print(f"{m}: done", file=sys.stderr, flush=True)
    results = [json.loads((args.out / f"{m}.json").read_text())
               for m in in_order([p.stem for p in args.out.glob("*.json")], SUITE)]
    text = table(results)
    runs = "\n".join(sorted({f"- {r['map']}: `{r.get('command', '')}`; {r.get('machine', '')}" for r in results}))
    print(text + "\n\n" + runs)
    write_text(args.out / "summary.md", "# Query speed: fbnt against grid A*\n\n" + text + "\n\n" + runs + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
