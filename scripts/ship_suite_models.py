"""Copy the field suite's checkpoints into models/ with their subgoal graph, and write models/MAP.train.txt.

    python scripts/ship_suite_models.py [--suite benchmarks/results/field_suite/default] [MAP ...]

Each checkpoint keeps its weights and training facts; the subgoal graph is added where the suite did not store
it (the planner then reads it instead of building it at setup). The report text is the suite's JSON report in
the form ``fbnt-ompl train`` prints.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fbnt_ompl.field.checkpoint import load_field, save_field
from fbnt_ompl.descent.descent import DEFAULT_GUARD
from fbnt_ompl.evaluate.report import format_report
from fbnt_ompl.descent.subgoals import field_graph, graph_to_dict
from fbnt_ompl.core.maps import load_map

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maps", nargs="*")
    ap.add_argument("--suite", default=str(ROOT / "benchmarks/results/field_suite/default"))
    args = ap.parse_args(argv)
    suite = Path(args.suite)
    maps = args.maps or sorted(p.stem for p in suite.glob("*.pt"))
    for m in maps:
        world = load_map(m)
        model = load_field(suite / f"{m}.pt", world)
        extra = dict(model.meta["extra"])
        if "subgoals" not in extra:
            extra["subgoals"] = graph_to_dict(field_graph(model, world), DEFAULT_GUARD)
        rep = json.loads((suite / f"{m}.json").read_text())
        extra["report"] = {k: v for k, v in rep.items() if k not in ("geodesic_m",)}
        save_field(ROOT / "models" / f"{m}.pt", model, world, extra=extra)
        (ROOT / "models" / f"{m}.train.txt").write_text(format_report(rep) + "\n")
        print(f"models/{m}.pt")
    return 0


if __name__ == "__main__":
    sys.exit(main())
