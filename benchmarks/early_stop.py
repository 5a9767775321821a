"""Where an early stop on the held-out loss would end each training of a field-suite folder.

The folder is what ``python benchmarks/field_suite.py --name held_out --config benchmarks/configs/held_out.yaml``
wrote: trainings with ``train.early_stop.pairs`` on, so that each map's report holds the held-out loss after every
epoch (``held_out``; the weights are those of the defaults). Per map the table gives the loss at a quarter, half,
three quarters and the end of training, its fall over the last quarter, and for each rule (``--patience`` x
``--min-delta``, from ``--start`` of training on, as ``train.early_stop`` applies it: the same
:class:`~fbnt_ompl.train.trainer.EarlyStop`) the epoch after which it would stop and the share of the epochs it
would save (a stopped training's quality is not known from the replay: train with the rule to measure it)::

    python benchmarks/early_stop.py benchmarks/results/field_suite/held_out --patience 5 10 20 --min-delta 0.005 0.01 0.02
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fbnt_ompl.bench.tables import md_table
from fbnt_ompl.field.train_config import EarlyStopConfig
from fbnt_ompl.train.trainer import EarlyStop

sys.path.insert(0, str(Path(__file__).resolve().parent))
from field_suite import SUITE  # noqa: E402
from train_speed import machines  # noqa: E402


def stop_epoch(losses: list[float], patience: int, min_delta: float, start: float) -> int | None:
    """Epochs a training with this rule would have run (None: to the end), replaying its held-out ``losses``."""
    rule = EarlyStop(EarlyStopConfig(pairs=1, patience=patience, min_delta=min_delta, start=start).validate())
    n = len(losses)
    for e, v in enumerate(losses):
        if rule.update(v, (e + 1) / n):
            return e + 1
    return None


def table(folder: Path, maps: list[str], patience: list[int], deltas: list[float], start: float) -> str:
    rules = [(p, d) for p in patience for d in deltas]
    head = ["map", "epochs", "held-out loss at 1/4, 1/2, 3/4, end", "fall in the last quarter"]
    head += [f"stop, patience {p}, {100 * d:g} %" for p, d in rules]
    rows = []
    for m in maps:
        path = folder / f"{m}.json"
        if not path.exists():
            continue
        h = json.loads(path.read_text()).get("held_out") or []
        if not h:
            continue
        n = len(h)
        at = [h[max(0, round(n * f) - 1)] for f in (0.25, 0.5, 0.75, 1.0)]
        row = [m, n, ", ".join(f"{v:.4f}" for v in at), f"{100 * (1 - at[3] / at[2]):.1f} %"]
        for p, d in rules:
            e = stop_epoch(h, p, d, start)
            row.append("-" if e is None else f"{e} ({100 * (1 - e / n):.0f} % saved)")
        rows.append(row)
    return md_table(head, rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="field-suite results folder of trainings that recorded the held-out loss")
    ap.add_argument("--maps", nargs="+", default=list(SUITE), help="maps (default: the suite's, where present)")
    ap.add_argument("--patience", nargs="+", type=int, default=[5, 10, 20], help="epochs without progress")
    ap.add_argument("--min-delta", nargs="+", type=float, default=[0.01], help="relative fall that counts")
    ap.add_argument("--start", type=float, default=0.5, help="fraction of training before which no stop is made")
    args = ap.parse_args(argv)
    if not args.folder.is_dir():
        print(f"early_stop.py: {args.folder}: not a results folder (expected what benchmarks/field_suite.py wrote)",
              file=sys.stderr)
        return 2
    try:
        for p in args.patience:
            for d in args.min_delta:
                EarlyStopConfig(pairs=1, patience=p, min_delta=d, start=args.start).validate()
    except ValueError as exc:
        print(f"early_stop.py: {exc}", file=sys.stderr)
        return 2
    text = table(args.folder, args.maps, args.patience, args.min_delta, args.start)
    if text.count("\n") < 2:
        print(f"early_stop.py: {args.folder}: no report with a recorded held-out loss (train.early_stop.pairs)",
              file=sys.stderr)
        return 2
    print(text)
    print(f"\n{args.folder} ({machines(args.folder)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
