"""Benchmark records and their statistics: one run of one planner on one query, success rates, time and length
statistics, the over-time rule, and the Markdown summary (what ``fbnt-ompl bench`` and ``demo`` print).

The status numbers are OMPL's (:data:`fbnt_ompl.ompl.planners.base.STATUSES`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Mapping, Optional

import numpy as np

from fbnt_ompl.ompl.planners.base import STATUSES, status_name

STATUS_NAMES = [description for _, description in STATUSES]
"""``ob.PlannerStatus`` values by number, as the log's ``status ENUM`` describes them."""
STATUS_TIMEOUT = [short for short, _ in STATUSES].index("timeout")
STATUS_CRASH = [short for short, _ in STATUSES].index("crash")

OVER_TIME_FACTOR = 1.1
"""A run is over time when it took longer than ``OVER_TIME_FACTOR * limit + OVER_TIME_SLACK_S`` seconds
(:func:`is_over_time`)."""
OVER_TIME_SLACK_S = 0.005
"""Seconds added to ``OVER_TIME_FACTOR * limit`` in the over-time rule: the cost of returning from a solve."""


@dataclass
class RunRecord:
    """One planner's run on one query, as the runner saw it."""

    query: int
    """Query index."""
    planner: str
    """Planner key (the ``planners`` dict key; OMPL logs it as ``geometric_<key>``)."""
    status: int
    """``ob.PlannerStatus`` number (see :data:`STATUS_NAMES`)."""
    time: float
    """Planning time in seconds as OMPL measured it (our wall time for a crash outside the planner)."""
    exact: bool = False
    """The problem definition holds an exact solution."""
    approximate: bool = False
    """The best solution is approximate."""
    valid: bool = False
    """The validator accepts the solution path (False when there is none)."""
    success: bool = False
    """``exact and valid``: what every success rate counts."""
    reason: str = ""
    """Why not valid (validator reason, ``no solution path``, or the crash message)."""
    path_len: Optional[float] = None
    """Validator path length in metres (None without a path)."""
    min_clearance: Optional[float] = None
    """Validator minimum clearance in metres (None without a path or when colliding)."""
    turning: Optional[float] = None
    """Total turning angle in radians (None without a path)."""
    n_waypoints: int = 0
    repaired: bool = False
    """The planner reported that it repaired its path."""
    crashed: bool = False
    """Status CRASH, or an exception escaped the planner or the benchmark."""
    path: Optional[np.ndarray] = field(default=None, repr=False)
    """The solution path ``[n, d]`` in metres, or None."""
    properties: dict[str, str] = field(default_factory=dict, repr=False)
    """Every OMPL run property as logged (``{"name TYPE": value}``), planner data included."""
    start: Optional[list] = None
    """The query's start in metres (``plan`` records; the benchmark keeps its queries apart)."""
    goal: Optional[list] = None
    """The query's goal in metres."""

    def judge(self, path: Optional[np.ndarray], validator, start, goal) -> "RunRecord":
        """Fill the path facts from ``validator``'s verdict on ``path [n, d]`` (or say why there is none); returns
        itself. ``success`` is ``exact and valid``."""
        if path is not None and len(path):
            v = validator(path, start, goal)
            self.path, self.valid, self.reason = path, bool(v.valid), v.reason
            self.path_len, self.turning = float(v.length), float(v.turning)
            self.min_clearance, self.n_waypoints = finite_or_none(v.min_clearance), int(v.n_waypoints)
        else:
            self.reason = "crash" if self.crashed else "no solution path"
        self.success = self.exact and self.valid
        return self

    def plan_dict(self) -> dict:
        """The record as ``fbnt-ompl plan --json`` writes it (the CLI contract: ``start, goal, planner, status,
        time_s, path, length, valid, min_clearance``, and ``reason`` for a path the validator rejects)."""
        has_path = self.path is not None and len(self.path) > 0
        out = {"start": self.start, "goal": self.goal, "planner": self.planner, "status": status_name(self.status),
               "time_s": self.time,
               "path": np.round(self.path, 6).tolist() if has_path else [],
               "length": self.path_len if has_path else 0.0, "valid": self.valid, "min_clearance": self.min_clearance}
        if has_path and not self.valid:
            out["reason"] = self.reason
        return out

    def to_dict(self) -> dict:
        """Plain dict for JSON (path as a nested list)."""
        d = asdict(self)
        d["path"] = None if self.path is None else np.asarray(self.path).tolist()
        for k in ("start", "goal"):
            if d[k] is None:
                del d[k]
        d["status_name"] = STATUS_NAMES[self.status] if 0 <= self.status < len(STATUS_NAMES) else str(self.status)
        return d

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "RunRecord":
        """The record :meth:`to_dict` wrote (``runs.json``)."""
        names = {f.name for f in fields(cls)}
        kwargs = {k: v for k, v in data.items() if k in names}
        if kwargs.get("path") is not None:
            kwargs["path"] = np.asarray(kwargs["path"], float)
        return cls(**kwargs)


def finite_or_none(x: Optional[float]) -> Optional[float]:
    """``x`` as a float when finite, else None (JSON has no inf or NaN)."""
    return float(x) if x is not None and math.isfinite(x) else None


def _stats(values) -> dict[str, Optional[float]]:
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], float)
    if len(x) == 0:
        return {"mean": None, "std": None, "median": None, "min": None, "max": None}
    return {"mean": float(x.mean()), "std": float(x.std()), "median": float(np.median(x)),
            "min": float(x.min()), "max": float(x.max())}


def over_time_threshold(time_limit: float, factor: float = OVER_TIME_FACTOR,
                        slack: float = OVER_TIME_SLACK_S) -> float:
    """Seconds above which a run counts as over time: ``factor * time_limit + slack``."""
    return factor * time_limit + slack


def is_over_time(seconds: float, time_limit: float, factor: float = OVER_TIME_FACTOR,
                 slack: float = OVER_TIME_SLACK_S) -> bool:
    """Whether a run of ``seconds`` took longer than :func:`over_time_threshold` (False for NaN or inf).

    The rule is relative so that it means the same at every limit: 10 % over, plus 5 ms to return. It counts
    every such run, whoever is to blame: ``ot.Benchmark`` evaluates its termination condition only every
    0.1 s, so at limits below about 1 s a planner that runs until that condition turns true can count as over
    time too. Planners here that know their limit (a ``time_limit`` attribute, set by :func:`run_benchmark`)
    stop at it.
    """
    return math.isfinite(seconds) and seconds > over_time_threshold(time_limit, factor, slack)


def common_queries(records: list[RunRecord], planners: list[str], n_queries: int) -> set[int]:
    """Queries solved by every planner that solved at least one query (all queries if none did)."""
    solved = {p: {r.query for r in records if r.planner == p and r.success} for p in planners}
    common = set(range(n_queries))
    for p in planners:
        if solved[p]:
            common &= solved[p]
    return common


def bench_statistics(records: list[RunRecord], planners: list[str], n_queries: int, time_limit: float,
              over_time_factor: float = OVER_TIME_FACTOR,
              over_time_slack: float = OVER_TIME_SLACK_S) -> dict[str, dict]:
    """Per-planner statistics over ``records`` (all queries).

    Keys per planner: ``n_runs``, ``n_success`` and ``success_rate`` (exact AND valid, over all
    queries), ``n_exact``, ``n_approximate``, ``n_invalid`` (exact but rejected by the validator),
    ``n_crash``, ``n_timeout`` (status TIMEOUT), ``n_over_time`` (took longer than
    ``over_time_factor * time_limit + over_time_slack`` seconds, :func:`is_over_time`; success does not depend on it),
    ``n_repaired``; ``time`` (seconds, over successful runs) and ``time_all`` (over all runs), each
    ``{mean, std, median, min, max}``; ``length`` and ``clearance`` (metres) and ``turning``
    (radians) over successful runs; ``length_common`` over :func:`common_queries` (the queries
    solved by every planner that solved any, so a planner that always fails does not empty it).
    """
    by = {p: [r for r in records if r.planner == p] for p in planners}
    solved_by_all = common_queries(records, planners, n_queries)
    out = {}
    for p in planners:
        rs = by[p]
        ok = [r for r in rs if r.success]
        out[p] = {
            "n_runs": len(rs),
            "n_success": len(ok),
            "success_rate": len(ok) / n_queries if n_queries else 0.0,
            "n_exact": sum(r.exact for r in rs),
            "n_approximate": sum(r.approximate for r in rs),
            "n_invalid": sum(r.exact and not r.valid for r in rs),
            "n_crash": sum(r.crashed for r in rs),
            "n_timeout": sum(r.status == STATUS_TIMEOUT for r in rs),
            "n_over_time": sum(is_over_time(r.time, time_limit, over_time_factor, over_time_slack) for r in rs),
            "n_repaired": sum(r.repaired for r in rs),
            "time": _stats(r.time for r in ok),
            "time_all": _stats(r.time for r in rs),
            "length": _stats(r.path_len for r in ok),
            "length_common": _stats(r.path_len for r in ok if r.query in solved_by_all),
            "clearance": _stats(r.min_clearance for r in ok),
            "turning": _stats(r.turning for r in ok),
        }
    return out


def _ms(s: dict, key: str, digits: int = 3) -> str:
    m, sd = s[key]["mean"], s[key]["std"]
    return "–" if m is None else f"{m:.{digits}f} ± {sd:.{digits}f}"


def _flatten(d: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    rows = []
    for k, v in d.items():
        if isinstance(v, Mapping):
            rows += _flatten(v, f"{prefix}{k} / ")
        else:
            rows.append((f"{prefix}{k}", v))
    return rows


def summary_markdown(summary: dict) -> str:
    """The summary as Markdown tables (planners, then the extra rows)."""
    cfg = summary["config"]
    lines = [f"# Benchmark: {cfg['map']} ({cfg['n_queries']} queries, robot radius {cfg['robot_radius']} m, "
             f"time limit {cfg['time_limit']} s, seed {cfg['seed']})", "",
             "Success = exact solution AND accepted by the validator. Time and length over successful runs; "
             "'common' length over the queries solved by every planner that solved any "
             f"({summary['n_queries_solved_by_all']}). Over time: runs longer than "
             f"{OVER_TIME_FACTOR:g} x the limit + {OVER_TIME_SLACK_S:g} s "
             f"({over_time_threshold(cfg['time_limit']):.4g} s).", "",
             "| Planner | Success | Rate | Time mean ± std [s] | Time median [s] | Length mean ± std [m] "
             "| Length common [m] | Min clearance mean [m] | Invalid | Crashes | Timeouts | Over time | Repaired |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, s in summary["planners"].items():
        med = s["time"]["median"]
        lc = s["length_common"]["mean"]
        cl = s["clearance"]["mean"]
        lines.append(
            f"| {name} | {s['n_success']}/{cfg['n_queries']} | {100 * s['success_rate']:.1f}% | {_ms(s, 'time', 4)} "
            f"| {'–' if med is None else f'{med:.4f}'} | {_ms(s, 'length')} | {'–' if lc is None else f'{lc:.3f}'} "
            f"| {'–' if cl is None else f'{cl:.3f}'} | {s['n_invalid']} | {s['n_crash']} | {s['n_timeout']} "
            f"| {s['n_over_time']} | {s['n_repaired']} |")
    ranges = summary.get("by_range")
    if ranges:
        rows = [ranges[name] for name in summary["planners"] if name in ranges]
        bins = [r["bin"] for r in rows[0]] if rows else []
        lines += ["", "Success by geodesic length of the query (FMM from the start; queries per bin in brackets):", "",
                  "| Planner | " + " | ".join(f"{b} m" for b in bins) + " |", "|---|" + "---|" * len(bins)]
        for name in summary["planners"]:
            if name in ranges:
                lines.append(f"| {name} | " + " | ".join(
                    f"{100 * r['success']:.1f}% ({r['queries']})" if r["queries"] else "–" for r in ranges[name]) + " |")
    quality = summary.get("quality")
    if quality:
        f = lambda x, fmt="{:.2f}": "–" if x is None else fmt.format(x)  # noqa: E731
        lines += ["", "Path quality against FMM's time-optimal path on the same query (travel time under the TSDF "
                  "speed; over the queries both solved):", "",
                  "| Planner | Compared | Time / FMM median | Time / FMM p90 | Length / geodesic median "
                  "| Min clearance median [m] (FMM's) | Clearance ratio |", "|---|---|---|---|---|---|---|"]
        for name in summary["planners"]:
            if name in quality:
                qd, c = quality[name], quality[name]["clearance"]
                lines.append(f"| {name} | {qd['queries']} | {f(qd['time_ratio']['median'])} | "
                             f"{f(qd['time_ratio']['p90'])} | {f(qd['length_ratio']['median'])} | "
                             f"{f(c['median_m'], '{:.3f}')} ({f(c['fmm_median_m'], '{:.3f}')}) | {f(c['ratio'])} |")
    extra = _flatten(summary.get("extra") or {})
    if extra:
        lines += ["", "| Extra | Value |", "|---|---|"]
        lines += [f"| {k} | {v:.4g} |" if isinstance(v, float) else f"| {k} | {v} |" for k, v in extra]
    if summary.get("errors"):
        lines += ["", "## Errors", ""] + [f"- {e}" for e in summary["errors"]]
    return "\n".join(lines) + "\n"
