"""What the benchmark scripts (``benchmarks/*.py``) share around their tables: Markdown rows, the results folder
and its ``summary.md``, the flags that name them, and the report of failed jobs.

Every table the scripts print or write is GitHub Markdown of one form: ``| a | b |`` rows under a ``|---|---|``
rule. A script with a results folder runs its missing jobs into it (``--jobs`` at a time,
:func:`fbnt_ompl.sweep.run.run_jobs`; ``--force`` redoes those done), writes ``summary.md`` over everything the
folder holds, and with ``--table-only`` runs nothing and writes only where ``--out`` says.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable, Iterable, Optional, Sequence


def md_row(cells: Iterable) -> str:
    """One table row: ``| a | b |``."""
    return "| " + " | ".join(str(c) for c in cells) + " |"


def md_rule(columns: int) -> str:
    """The rule under a header of ``columns`` columns: ``|---|---|``."""
    return "|" + "---|" * columns


def md_head(head: Sequence) -> str:
    """A header row and its rule (two lines)."""
    return md_row(head) + "\n" + md_rule(len(head))


def md_table(head: Sequence, rows: Iterable[Sequence]) -> str:
    """A whole table: the header, its rule and a row per item of ``rows`` (no newline at the end)."""
    return "\n".join([md_head(head), *(md_row(r) for r in rows)])


def in_order(names: Iterable[str], first: Sequence[str]) -> list[str]:
    """``names`` without repeats: those in ``first`` in its order, then the others sorted (the rows of a summary:
    a script's defaults first, then whatever else its folder holds)."""
    names = set(names)
    return [n for n in first if n in names] + sorted(names - set(first))


def add_results_arguments(parser: argparse.ArgumentParser, default: str, items: str = "maps",
                          writes: str = "summary.md", table_only: bool = True, force: bool = True) -> None:
    """``--jobs``, ``--force`` (with ``force``), ``--out`` (default folder ``default``) and, with ``table_only``,
    ``--table-only``: the flags of a script that runs ``items`` into a results folder and writes ``writes`` there."""
    parser.add_argument("--jobs", type=int, default=2, help=f"{items} at a time (one process and torch thread each)")
    if force:
        parser.add_argument("--force", action="store_true", help=f"redo {items} whose results exist")
    if not table_only:
        parser.add_argument("--out", default=None, help=f"results folder (default {default})")
        return
    parser.add_argument("--out", default=None, help=f"results folder (default {default}); with --table-only, also "
                        f"where to write {writes} (else nothing is written)")
    parser.add_argument("--table-only", action="store_true",
                        help="run nothing: print the tables of what exists (written only with --out)")


def results_folder(args: argparse.Namespace, default: Path, script: str, run_first: str = "the benchmark"
                   ) -> tuple[Path, bool]:
    """The results folder of ``--out`` (else ``default``), absolute and put back into ``args.out``, and whether
    to write there: not in a ``--table-only`` run without ``--out``. A table-only run of a folder that does not
    exist ends the script: one line on stderr, exit code 2."""
    write = args.out is not None or not args.table_only  # a table-only run writes only where it is told to
    out = Path(args.out or default).resolve()
    args.out = str(out)
    if args.table_only and not out.is_dir():
        print(f"{script}: error: {out}: no results folder (run {run_first} first, or give --out)", file=sys.stderr)
        raise SystemExit(2)
    return out, write


def write_text(path: Path, text: str) -> None:
    """``text`` into ``path``, atomically (a summary)."""
    from fbnt_ompl.core.io import atomic_write

    with atomic_write(path) as fh:
        fh.write(text)


def free_space(rep: dict) -> str:
    """A result's free space for a table's "free m^2" column: the area, or for a 3D map its volume, marked m^3 (the
    workers store ``free_area_m2``, the world's free area or volume, and ``dim``)."""
    v = rep.get("free_area_m2", 0.0)
    return f"{v:.0f} m^3" if rep.get("dim") == 3 else f"{v:.0f}"


def with_machine(text: str) -> str:
    """A summary's text with the machine and commit after it (:func:`fbnt_ompl.bench.machine.machine_line`)."""
    from fbnt_ompl.bench.machine import machine_line

    return f"{text}\n\n{machine_line()}\n"


def report_failures(failed: dict[int, Optional[str]], jobs: list, label: Callable = str) -> None:
    """A line on stderr per failed job of :func:`fbnt_ompl.sweep.run.run_jobs`' result: ``LABEL: failed: CAUSE``."""
    for k, cause in failed.items():
        if cause is not None:
            print(f"{label(jobs[k])}: failed: {cause}", file=sys.stderr)
