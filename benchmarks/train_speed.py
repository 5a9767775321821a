"""Training cost against quality, per suite map: two field-suite result folders side by side.

Each folder is what ``python benchmarks/field_suite.py --name NAME [--config ...]`` wrote (one JSON per map with
the training's CPU and wall seconds and the field's report). For every map both have, the table gives the CPU
seconds before and after and their ratio, the seconds per epoch, and the quality figures next to them: the
planner's validated success, the field's own descent and eq. 9 alone, T against FMM, T / optimum and the planner's
path travel time against FMM's path (medians). Run both folders on the same machine, at the same time, for a ratio
that means something (the machines are noisy); each folder's summary names its commit and machine::

    python benchmarks/train_speed.py --before benchmarks/results/field_suite/wall_normal \\
        --after benchmarks/results/field_suite/epochs40
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fbnt_ompl.bench.tables import md_table

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))
from field_suite import SUITE  # noqa: E402


def _pct(rep: dict, key: str) -> str:
    return f"{100 * rep[key]['success']:.1f}" if key in rep else "-"


def _f(x, fmt: str = "{:.3f}") -> str:
    return fmt.format(x) if isinstance(x, (int, float)) else "-"


def _figures(rep: dict) -> dict:
    """The figures of one map's report that the table compares."""
    quality = rep.get("success_guarded", {}).get("quality", {})
    return {"cpu": rep.get("cpu_s"), "wall": rep.get("train_s"), "epochs": rep.get("epochs"),
            "planner": _pct(rep, "success_guarded"), "own": _pct(rep, "success_field"), "eq9": _pct(rep, "success"),
            "fmm": rep.get("fmm_relative_error", {}).get("median"), "bound": rep.get("bound", {}).get("median"),
            "time": quality.get("time_ratio", {}).get("median")}


def table(before: Path, after: Path, maps: list[str]) -> str:
    """The Markdown table of ``maps`` found in both folders."""
    head = ["map", "CPU s before", "CPU s after", "ratio", "s / epoch before, after", "planner %", "own descent %",
            "eq. 9 alone %", "T vs FMM median", "T / optimum median", "path time / FMM path median"]
    rows = []
    for m in maps:
        pb, pa = before / f"{m}.json", after / f"{m}.json"
        if not (pb.exists() and pa.exists()):
            continue
        b, a = _figures(json.loads(pb.read_text())), _figures(json.loads(pa.read_text()))
        ratio = a["cpu"] / b["cpu"] if a["cpu"] and b["cpu"] else None
        per = [x["wall"] / x["epochs"] if x["wall"] and x["epochs"] else None for x in (b, a)]
        rows.append([m, _f(b["cpu"], "{:,.0f}"), _f(a["cpu"], "{:,.0f}"), _f(ratio, "{:.2f}x"),
                     f"{_f(per[0], '{:.2f}')}, {_f(per[1], '{:.2f}')}",
                     f"{b['planner']} -> {a['planner']}", f"{b['own']} -> {a['own']}", f"{b['eq9']} -> {a['eq9']}",
                     f"{_f(b['fmm'])} -> {_f(a['fmm'])}", f"{_f(b['bound'])} -> {_f(a['bound'])}",
                     f"{_f(b['time'])} -> {_f(a['time'])}"])
    return md_table(head, rows)


def machines(folder: Path) -> str:
    """The machine line of a folder's summary (its commit and machine)."""
    p = folder / "summary.md"
    lines = [ln for ln in p.read_text().splitlines() if ln.startswith("machine:")] if p.exists() else []
    return lines[-1] if lines else "machine: (no summary.md)"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, required=True, help="field-suite results folder of the baseline")
    ap.add_argument("--after", type=Path, required=True, help="field-suite results folder of the change")
    ap.add_argument("--maps", nargs="+", default=list(SUITE), help="maps to compare (default: the suite)")
    args = ap.parse_args(argv)
    for folder in (args.before, args.after):
        if not folder.is_dir():
            ap.error(f"{folder}: not a results folder (expected what benchmarks/field_suite.py wrote)")
    print(table(args.before, args.after, args.maps))
    print(f"\nbefore: {args.before} ({machines(args.before)})\nafter: {args.after} ({machines(args.after)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
