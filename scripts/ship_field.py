"""Ship field-suite trainings as the maps' checkpoints in models/.

``benchmarks/field_suite.py`` trains with :func:`fbnt_ompl.pipeline.train_and_save`, as ``fbnt-ompl train`` does,
and keeps ``RESULTS/MAP.pt`` with its report ``RESULTS/MAP.json`` (200 queries). This copies the checkpoint to
``models/MAP.pt`` and writes the report as ``models/MAP.train.txt`` (the lines ``fbnt-ompl train`` prints)::

    python scripts/ship_field.py benchmarks/results/field_suite/wall_normal room-64-64-8 [MAP ...]
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from fbnt_ompl.core.io import atomic_write
from fbnt_ompl.core.shipped import data_dir
from fbnt_ompl.evaluate.report import format_report


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", help="a field-suite results folder holding MAP.pt and MAP.json")
    ap.add_argument("maps", nargs="+")
    args = ap.parse_args()
    results = Path(args.results)
    for m in args.maps:
        for ext in (".pt", ".json"):
            if not (results / f"{m}{ext}").is_file():
                print(f"error: {results / (m + ext)}: not found (expected a field-suite training of {m})",
                      file=sys.stderr)
                return 2
    models = data_dir("models")
    for m in args.maps:
        report = json.loads((results / f"{m}.json").read_text())
        with atomic_write(models / f"{m}.pt", "wb") as fh, open(results / f"{m}.pt", "rb") as src:
            shutil.copyfileobj(src, fh)
        with atomic_write(models / f"{m}.train.txt") as fh:
            fh.write(format_report(report) + "\n")
        print(f"{m}: {models / (m + '.pt')}, {models / (m + '.train.txt')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
