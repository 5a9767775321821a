"""Where the field's descent direction is wrong, by optimal travel time (fbnt_ompl.evaluate.directions).

    python benchmarks/field_directions.py --models models --maps building_31 willow_garage
    python benchmarks/field_directions.py --models benchmarks/results/field_suite/path_bound --maps building_31

For each map, ``MODELS/MAP.pt`` is loaded; at 300 seeded free points for each of 12 seeded goals the cosine
between ``-grad T`` and FMM's optimal descent direction is taken. Prints per bin of optimal travel time: the median
cosine, the fraction of points more than 60 degrees off (wrong) and pointing away (cosine below 0), the wrong
fraction in subdomain cores against overlaps (seams) and in free space against the slow band along walls, and the
median of T / the optimal time. ``--out`` writes the figures as JSON.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from fbnt_ompl.bench.machine import machine_line
from fbnt_ompl.bench.tables import md_head, md_row
from fbnt_ompl.cli.args import count, seed
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.io import write_json
from fbnt_ompl.core.maps import load_map
from fbnt_ompl.evaluate.directions import direction_agreement
from fbnt_ompl.field.checkpoint import load_field


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.0f} %"


HEAD = ["map", "optimal time", "points", "cos median", "wrong (> 60 deg)", "reversed", "wrong in cores",
        "wrong at seams (points)", "wrong in free space", "wrong in the slow band (points)", "T / optimum median"]


def rows(name: str, rep: dict) -> str:
    """Markdown rows of one map's :func:`direction_agreement` (bins with at least 20 points)."""
    return "\n".join(md_row([name, f"{b['bin']} s", b["points"], f"{b['cos_median']:.2f}", _pct(b["wrong"]),
                              _pct(b["reversed"]), _pct(b["interior"]["wrong"]),
                              f"{_pct(b['seam']['wrong'])} ({b['seam']['points']})", _pct(b["free"]["wrong"]),
                              f"{_pct(b['slow']['wrong'])} ({b['slow']['points']})", f"{b['time_ratio']:.2f}"])
                      for b in rep["bins"] if b["points"] >= 20)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="models", help="folder of MAP.pt checkpoints")
    ap.add_argument("--maps", nargs="+", required=True)
    ap.add_argument("--goals", type=count("goals"), default=12, help="seeded goals per map (default 12)")
    ap.add_argument("--points", type=count("points"), default=300, help="seeded points per goal (default 300)")
    ap.add_argument("--seed", type=seed, default=0, help="seed of the goals and points (default 0)")
    ap.add_argument("--out", default=None, help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    out = {}
    try:
        loaded = []
        for m in args.maps:  # every input checked before the long work
            world = load_map(m)
            loaded.append((m, world, load_field(Path(args.models) / f"{Path(m).stem}.pt", world)))
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(md_head(HEAD))
    for m, world, model in loaded:
        out[m] = direction_agreement(model, world, args.goals, args.points, args.seed)
        print(rows(m, out[m]), flush=True)
    print(f"\nmodels: {args.models}; {args.goals} goals x {args.points} points, seed {args.seed}\n{machine_line()}")
    if args.out:
        write_json(args.out, {"models": str(args.models), "maps": out, "machine": machine_line()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
