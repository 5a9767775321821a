"""Run every query with every planner through ``ompl.tools.Benchmark`` and write logs, DB, summary and plots.

One shared ``SimpleSetup`` (one FCL model, one validity checker) serves all planners; each query
is one OMPL experiment (``runCount`` 1) named ``query_XXX``. After each run a post-run event
judges the problem definition's solution path with the project's :class:`~fbnt_ompl.core.validate.Validator`
and adds run properties ``valid``, ``success`` (exact and valid), ``min_clearance``, ``path_len``,
``turning`` and ``repaired`` to the log, so they become columns of the database's ``runs`` table.

What ``ot.Benchmark`` (OMPL 1.7.0, ``Benchmark::benchmark``) does around each run, which matters
for planners that keep state across queries:

* before the runs it calls ``setProblemDefinition(ss's pdef)`` on every planner and ``setup()``
  on those not yet set up, then the planner-switch event and ``SimpleSetup.setup()``;
* before **every** run it calls ``planner.clear()`` (and clears the solution paths and the motion
  counter), then the pre-run event; **after the last run of each planner it calls ``clear()`` again**;
* it solves with ``planner.solve(ptc, 0.1)`` where ``ptc`` is time limit OR memory limit, evaluated by
  a thread every 0.1 s (a Python planner polling it at a 0.02 s limit saw it turn true after 0.11 s); Python
  planners must poll ``ptc`` themselves, a Python exception escaping ``solve()`` aborts
  ``benchmark()`` (this runner then records a crash and reruns the remaining planners);
* with ``Request.simplify`` it simplifies the solution *before* the post-run event; this runner
  turns that off, so the path judged is exactly what the planner returned;
* ``setup()`` (e.g. a field or roadmap precomputed there) happens while configuring, outside the
  timed ``time`` of any run; ``getPlannerData()`` is called after each run and its
  ``properties`` are copied into the run (this runner renames keys without a ``TYPE`` suffix);
* by the C++ source, an exception escaping ``solve()`` of a planner that *has progress
  properties* destroys the still-joinable progress thread: ``std::terminate``, the process dies.
  Python planners must catch everything in ``solve()`` and return ``CRASH``.

So a C++ ``og.LazyPRM`` added directly loses its roadmap at every run; a planner that must keep
a roadmap has to override ``clear()`` (a Python ``ob.Planner`` wrapper whose ``clear()`` only
calls the inner planner's ``clearQuery()``). The runner creates each planner once and reuses the
instance for all queries. It does not call ``clearQuery()`` itself: Benchmark's ``clear()`` already
does more, and in the 1.7.0 (Boost.Python) wheel calling ``clearQuery()`` *from Python* on a Python
``ob.Planner`` subclass that does not override it recurses without end (``RecursionError``).
"""

from __future__ import annotations

import logging
import math
import os
import time
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence

import numpy as np

from fbnt_ompl.ompl import ob, og, ot, ou, set_log_level
from fbnt_ompl.bench.omplog import ExperimentLog, PlannerLog, logs_to_db, merge_experiments, parse_log, write_log
from fbnt_ompl.bench.figures import plot_distributions, plot_query
from fbnt_ompl.ompl.records import (STATUS_CRASH, RunRecord, common_queries, over_time_threshold,
                                     bench_statistics, summary_markdown)
from fbnt_ompl.core.io import atomic_write, write_json
from fbnt_ompl.core.shipped import portable_path
from fbnt_ompl.ompl.setup import path_to_array, to_state
from fbnt_ompl.ompl.planners.base import PythonPlanner
from fbnt_ompl.ompl.registry import sampling_key
from fbnt_ompl.ompl.session import reseed_ompl, seed_ompl
from fbnt_ompl.ompl.scene import Scene
from fbnt_ompl.core.world import GridWorld

log = logging.getLogger(__name__)

__all__ = ["PlannerFactory", "run_benchmark", "run_queries", "write_results"]

PlannerFactory = Callable[[ob.SpaceInformation], ob.Planner]
"""Builds one planner for the shared space information; called once per planner per benchmark."""

DEFAULT_MEMORY_LIMIT_MB = 1.0e6
"""Per-run memory limit handed to OMPL, in MB: large enough never to stop a run."""


def _fmt_bool(x: bool) -> str:
    return "1" if x else "0"


class _Session:
    """State shared by the benchmark events of one :func:`run_benchmark` call."""

    def __init__(self, ss: og.SimpleSetup, validator, instances: dict[str, ob.Planner], bar, seed: int = 0):
        self.ss = ss
        self.seed = int(seed)
        self.validator = validator
        self.instances = instances
        self.by_ompl_name = {p.getName(): key for key, p in instances.items()}
        self.bar = bar
        self.dim = validator.world.dim
        self.query = -1
        self.start = self.goal = None
        self.records: dict[tuple[int, str], RunRecord] = {}
        self.run_started: dict[str, float] = {}

    def key_of(self, planner) -> str:
        name = planner.getName()
        return self.by_ompl_name.get(name, name)

    # events (called by OMPL; they must never raise, an exception would abort benchmark())
    def pre_run(self, planner) -> None:
        try:
            key = self.key_of(planner)
            # the run samples the same in a shard as in a serial run, and as its raw or refined variant
            reseed_ompl(self.seed, self.query, sampling_key(key))
            self.run_started[key] = time.perf_counter()
        except Exception:  # noqa: BLE001
            log.exception("pre-run event failed")

    def post_run(self, planner, run) -> None:
        try:
            self._post_run(planner, run)
        except Exception:  # noqa: BLE001
            log.exception("post-run event failed for query %d", self.query)

    def _post_run(self, planner, run) -> None:
        key = self.key_of(planner)
        _normalise_properties(run)
        status = int(run["status ENUM"]) if "status ENUM" in run else 0
        elapsed = float(run["time REAL"]) if "time REAL" in run else math.nan
        exact = "solved BOOLEAN" in run and run["solved BOOLEAN"] == "1"
        approximate = "approximate solution BOOLEAN" in run and run["approximate solution BOOLEAN"] == "1"
        rec = RunRecord(query=self.query, planner=key, status=status, time=elapsed, exact=exact,
                        approximate=approximate, crashed=status == STATUS_CRASH)
        path = path_to_array(self.ss.getSolutionPath(), self.dim) if self.ss.haveSolutionPath() else None
        rec.judge(path, self.validator, self.start, self.goal)
        reported = next((k for k in ("repaired BOOLEAN", "repaired REAL", "repaired INTEGER", "repaired STRING")
                         if k in run), None)
        if reported is not None:  # the planner put it in its PlannerData properties
            rec.repaired = run[reported].strip() not in ("", "0", "false", "False")
            if reported != "repaired BOOLEAN":
                del run[reported]
        else:
            rec.repaired = bool(getattr(self.instances.get(key, planner), "repaired", False))
        run["valid BOOLEAN"] = _fmt_bool(rec.valid)
        run["success BOOLEAN"] = _fmt_bool(rec.success)
        run["repaired BOOLEAN"] = _fmt_bool(rec.repaired)
        for name, value in (("path_len REAL", rec.path_len), ("min_clearance REAL", rec.min_clearance),
                            ("turning REAL", rec.turning)):
            if value is not None:
                run[name] = repr(float(value))
        rec.properties = {e.key(): e.data() for e in run}
        self.records[(self.query, key)] = rec
        if self.bar is not None:
            self.bar.update(1)


_SQL_TYPES = ("REAL", "INTEGER", "BOOLEAN", "STRING", "ENUM", "TEXT")


def _infer_type(value: str) -> str:
    """REAL for any number (one type per name across runs, whatever each value looks like), else STRING."""
    try:
        float(value)
        return "REAL"
    except ValueError:
        return "STRING"


def _normalise_properties(run) -> None:
    """Give every run property the ``"name words TYPE"`` form the log and database need.

    ``Benchmark`` copies the planner's ``PlannerData.properties`` into the run as they are; a key
    without a type (``"repaired"``) would make the statistics script (and :mod:`omplog`) fail, and
    characters other than letters, digits, ``_`` and spaces make bad SQL columns. Such keys are
    renamed (type from the value: REAL for a number, else STRING).
    """
    for key, value in [(e.key(), e.data()) for e in run]:
        tokens = key.split()
        clean = ["".join(ch if (ch.isalnum() or ch == "_") else "_" for ch in t) for t in tokens]
        typed = len(tokens) >= 2 and tokens[-1] in _SQL_TYPES
        if typed and clean == tokens:
            continue
        name = " ".join(clean[:-1] if typed else clean) or "property"
        new = f"{name} {tokens[-1] if typed else _infer_type(value.strip())}"
        del run[key]
        if new not in run:
            run[new] = value


def _crash_record(query: int, key: str, seconds: float, reason: str) -> RunRecord:
    return RunRecord(query=query, planner=key, status=STATUS_CRASH, time=seconds, crashed=True, reason=reason)


def _crash_run(p: PlannerLog, rec: RunRecord) -> None:
    """Give a planner block that has no run (``benchmark()`` aborted in it) one synthetic crash run."""
    values = {"time REAL": repr(rec.time), "status ENUM": str(STATUS_CRASH), "solved BOOLEAN": "0",
              "valid BOOLEAN": "0", "success BOOLEAN": "0", "repaired BOOLEAN": "0"}
    props = list(p.properties) or sorted(values)
    p.properties = props
    p.runs = [[values.get(prop, "") for prop in props]]


def _default_request(time_limit: float, memory_limit_mb: float):
    # Request(maxTime, maxMem, runCount, timeBetweenUpdates, displayProgress, saveConsoleOutput, simplify)
    return ot.Benchmark.Request(float(time_limit), float(memory_limit_mb), 1, 0.05, False, False, False)


def _run_query(session: _Session, qi: int, names: list[str], request, log_path: Path,
               params: list[tuple[str, str, str]]) -> list[str]:
    """Benchmark query ``qi`` with the planners ``names``; write its log. Returns error messages."""
    ss, inst = session.ss, session.instances
    errors: list[str] = []
    pending = list(names)
    parts: list[ExperimentLog] = []
    crashed: dict[str, RunRecord] = {}
    attempt = 0
    while pending:
        bench = ot.Benchmark(ss, f"query_{qi:03d}")
        for name, typ, value in params:
            bench.addExperimentParameter(name, typ, value)
        for key in pending:
            bench.addPlanner(inst[key])
        bench.setPreRunEvent(ot.PreSetupEvent(session.pre_run))
        bench.setPostRunEvent(ot.PostSetupEvent(session.post_run))
        session.run_started.clear()
        t0 = time.perf_counter()
        failure: Optional[BaseException] = None
        try:
            bench.benchmark(request)
        except Exception as exc:  # noqa: BLE001  (a Python exception escaped a planner or an event)
            failure = exc
        tmp = log_path.with_name(f".{log_path.name}.part{attempt}.tmp")
        try:
            if bench.saveResultsToFile(str(tmp)) and tmp.exists():
                parts.append(parse_log(tmp))
        except Exception:  # noqa: BLE001
            log.exception("query %d: could not save/read the benchmark log", qi)
        finally:
            if tmp.exists():
                tmp.unlink()
        done = {k for k in pending if (qi, k) in session.records}
        if failure is not None:
            active = bench.getStatus().activePlanner
            key = session.by_ompl_name.get(active.removeprefix("geometric_").removeprefix("control_"))
            if key not in pending or key in done:
                key = next((k for k in pending if k not in done), None)
            msg = f"{type(failure).__name__}: {failure}"
            log.warning("query %d: benchmark aborted in planner %s: %s", qi, key, msg)
            errors.append(f"query {qi} planner {key}: {msg}")
            if key is not None:
                started = session.run_started.get(key, t0)
                rec = _crash_record(qi, key, time.perf_counter() - started, msg)
                session.records[(qi, key)] = crashed[key] = rec
                done.add(key)
                if session.bar is not None:
                    session.bar.update(1)
        for key in pending:
            if key not in done:
                if failure is None:  # benchmark() returned but never ran it
                    msg = "no run recorded by ot.Benchmark"
                    errors.append(f"query {qi} planner {key}: {msg}")
                    session.records[(qi, key)] = crashed[key] = _crash_record(qi, key, 0.0, msg)
                    done.add(key)
                    if session.bar is not None:
                        session.bar.update(1)
        pending = [k for k in pending if k not in done]
        attempt += 1
    _write_query_log(parts, names, session, crashed, log_path)
    return errors


def _write_query_log(parts: list[ExperimentLog], names: list[str], session: _Session,
                     crashed: dict[str, RunRecord], log_path: Path) -> None:
    """One log per query: the single OMPL log, or the attempts merged with synthetic crash runs."""
    if not parts:
        log.error("no benchmark log for %s", log_path.name)
        return
    merged = parts[0]
    if len(parts) > 1 or crashed:
        blocks: dict[str, PlannerLog] = {}
        for part in parts:  # a later attempt's block wins only where the earlier one has no run
            for p in part.planners:
                key = session.by_ompl_name.get(p.name.removeprefix("geometric_").removeprefix("control_"), p.name)
                if key not in blocks or (not blocks[key].runs and p.runs):
                    blocks[key] = p
        merged.planners = []
        for key in names:
            p = blocks.get(key) or PlannerLog(name=f"geometric_{session.instances[key].getName()}")
            if not p.runs and key in crashed:
                _crash_run(p, crashed[key])
            merged.planners.append(p)
        merged.total_time = sum(p.total_time for p in parts)
    for p in merged.planners:  # Python planners declare no OMPL parameters: their settings join the block's
        key = session.by_ompl_name.get(p.name.removeprefix("geometric_").removeprefix("control_"))
        planner = session.instances.get(key)
        if isinstance(planner, PythonPlanner):
            have = {k for k, _ in p.common}
            p.common = p.common + sorted((k, v) for k, v in planner.settings().items() if k not in have)
    write_log(log_path, merged)


# --- entry point -----------------------------------------------------------------------------------


def success_by_range(world: GridWorld, robot_radius: float, queries: np.ndarray, records: list, names: list[str]
                     ) -> dict:
    """Validated success of each planner per geodesic length of the query (unit-speed FMM from the start, bins
    of :data:`~fbnt_ompl.evaluate.report.RANGE_BINS`): ``{"geodesic_m": [n], planner: by_range rows}``."""
    from fbnt_ompl.evaluate.report import by_range
    from fbnt_ompl.core.geodesic import geodesic_lengths

    d = world.dim
    q = np.asarray(queries, float)
    lengths = geodesic_lengths(world, robot_radius, q[:, :d], q[:, d:])  # [n] metres
    out: dict = {"geodesic_m": [round(float(x), 3) for x in lengths]}
    for name in names:
        ok = np.zeros(len(q), bool)
        for r in records:
            if r.planner == name and r.success:
                ok[r.query] = True
        out[name] = by_range(ok, lengths)
    return out


def quality_by_planner(world: GridWorld, robot_radius: float, queries: np.ndarray, records: list, names: list[str],
                       geodesic: Optional[np.ndarray] = None, validator=None) -> dict:
    """Each planner's successful paths against FMM's time-optimal path on the same query (the TSDF speed of the
    default :class:`~fbnt_ompl.field.config.SpeedConfig`): :func:`fbnt_ompl.evaluate.quality.path_quality` without
    its per-query list, by planner (one FMM solve per query; ``validator`` judges the paths, built when None)."""
    from fbnt_ompl.core.validate import Validator
    from fbnt_ompl.evaluate.quality import Reference, path_quality
    from fbnt_ompl.field.config import SpeedConfig

    q = np.asarray(queries, float)
    speed = SpeedConfig()
    validator = validator or Validator(world, robot_radius)
    ref = Reference.build(world, robot_radius, speed, q, validator=validator, geodesic=geodesic)
    out = {}
    for name in names:
        ok = np.zeros(len(q), bool)
        paths: list = [None] * len(q)
        for r in records:
            if r.planner == name and r.success:
                ok[r.query], paths[r.query] = True, r.path
        qd = path_quality(world, robot_radius, speed, paths, ok, ref, validator)
        qd.pop("per_query")
        out[name] = qd
    return out


def run_benchmark(world: GridWorld, robot_radius: float, planners: Mapping[str, PlannerFactory], queries: np.ndarray,
                  time_limit: float, out_dir: str | os.PathLike, seed: int = 0, scene: Optional[Scene] = None,
                  progress: bool = True, extra_info: Optional[Mapping[str, Any]] = None, *,
                  memory_limit_mb: float = DEFAULT_MEMORY_LIMIT_MB, plots: bool = True,
                  ompl_log_level: Optional[str] = "warn") -> dict:
    """Benchmark every planner on every query and write the results under ``out_dir``.

    Args:
        world: the map.
        robot_radius: robot disc/sphere radius in metres.
        planners: ``{key: factory(si) -> ob.Planner}``; each factory is called once and the instance
            reused for all queries (renamed to ``key``; OMPL logs it as ``geometric_<key>``).
        queries: ``[n, 2d]`` start/goal pairs in metres.
        time_limit: seconds per run (OMPL's ptc; Python planners must poll it themselves). Planners with a
            ``time_limit`` attribute (:class:`~fbnt_ompl.ompl.planners.fmm.FMMPlanner`) have it set to this, so they
            can stop at the limit although ``ot.Benchmark`` evaluates its ptc only every 0.1 s.
        out_dir: output folder: ``logs/query_XXX.log`` (one OMPL experiment per query),
            ``benchmark.db`` (Planner Arena schema), ``map.log`` and ``benchmark_map.db`` (one experiment named
            after the map whose runs are the queries: Planner Arena's distributions over them), ``runs.json`` (every run with its path),
            ``summary.json``, ``summary.md``, ``plots/time.png``, ``plots/length.png``,
            ``plots/query_XXX.png``.
        seed: OMPL RNG seed, set once per process (:func:`fbnt_ompl.ompl.session.seed_ompl`) before planners are built;
            each run reseeds OMPL from (seed, query, planner) (:func:`fbnt_ompl.ompl.session.reseed_ompl`).
        scene: the :class:`~fbnt_ompl.ompl.scene.Scene` of ``world`` and ``robot_radius`` the planners were built
            for (its OMPL setup runs the benchmark, its validator judges the paths); built when None.
        progress: show a tqdm bar over queries x planners.
        extra_info: extra summary rows, e.g. ``{"LazyPRM roadmap time [s]": 3.2,
            "FBNT training time [s]": 1800}`` (nested dicts are flattened).
        memory_limit_mb: per-run memory limit in MB (default: effectively none).
        plots: write the plots.
        ompl_log_level: OMPL console level while benchmarking (``debug`` ... ``none``; restored
            afterwards), or None to leave it alone. OMPL prints its "Configuring planners" lines
            before Benchmark silences its console.

    Returns:
        ``{"summary": <summary.json content>, "runs": [RunRecord], "files": {what: path},
        "instances": {key: the ob.Planner used}}`` (instances: e.g. to read a roadmap's size).
    """
    ran = run_queries(world, robot_radius, planners, queries, time_limit, out_dir, seed=seed, scene=scene,
                      progress=progress, memory_limit_mb=memory_limit_mb, ompl_log_level=ompl_log_level)
    experiments = [parse_log(p) for p in ran["logs"]]  # read once: the per-query database and the per-map one
    result = write_results(world, robot_radius, list(planners), queries, ran["runs"], experiments, time_limit,
                           out_dir, seed=seed, wall_time_s=ran["wall_time_s"], extra_info=extra_info,
                           errors=ran["errors"], memory_limit_mb=memory_limit_mb, plots=plots,
                           validator=ran["validator"])
    result["instances"] = ran["instances"]
    return result


def run_queries(world: GridWorld, robot_radius: float, planners: Mapping[str, PlannerFactory], queries: np.ndarray,
                time_limit: float, out_dir: str | os.PathLike, seed: int = 0, scene: Optional[Scene] = None,
                progress: bool = True, *, query_ids: Optional[Sequence[int]] = None,
                memory_limit_mb: float = DEFAULT_MEMORY_LIMIT_MB, ompl_log_level: Optional[str] = "warn") -> dict:
    """The runs of :func:`run_benchmark` without its results: one OMPL log per query in ``out_dir/logs``.

    ``query_ids`` numbers the queries (default ``0..n-1``): a shard of a larger benchmark passes the indices its
    queries have there, so its experiments, logs and records are named as in the whole run. Returns
    ``{"runs": [RunRecord], "logs": [log paths], "errors": [str], "wall_time_s", "instances"}``.
    """
    from tqdm import tqdm

    out = Path(out_dir)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    queries = np.asarray(queries, float).reshape(-1, 2 * world.dim)
    ids = list(range(len(queries))) if query_ids is None else [int(i) for i in query_ids]
    if len(ids) != len(queries):
        raise ValueError(f"{len(ids)} query ids for {len(queries)} queries")
    if not planners:
        raise ValueError("no planners to benchmark")
    if not time_limit > 0:
        raise ValueError(f"time limit {time_limit}: expected a positive number of seconds")
    seed_ompl(seed)
    scene = scene if scene is not None else Scene.build(world, robot_radius)
    ss, si, validator = scene.ss, scene.si, scene.validator
    space = ss.getStateSpace()
    names = list(planners)
    instances: dict[str, ob.Planner] = {}
    for key in names:
        p = planners[key](si)
        if p.getName() != key:
            p.setName(key)
        if hasattr(p, "time_limit"):  # planners that budget their own work (FMMPlanner) get the run's limit
            p.time_limit = float(time_limit)
        instances[key] = p
    if len({p.getName() for p in instances.values()}) != len(instances):
        raise ValueError("planner names must be unique")

    old_level = ou.getLogLevel()
    if ompl_log_level is not None:
        set_log_level(ompl_log_level)
    bar = tqdm(total=len(queries) * len(names), desc="benchmark", unit="run", disable=not progress, dynamic_ncols=True)
    session = _Session(ss, validator, instances, bar, seed)
    request = _default_request(time_limit, memory_limit_mb)
    errors: list[str] = []
    log_paths = []
    t_start = time.perf_counter()
    try:
        for qi, q in zip(ids, queries):
            d = world.dim
            session.query, session.start, session.goal = qi, q[:d].copy(), q[d:].copy()
            s, g = to_state(space, q[:d]), to_state(space, q[d:])
            ss.setStartAndGoalStates(s, g)  # same ProblemDefinition object: the planners see the new query
            params = [("query", "INTEGER", str(qi)), ("map", "STRING", world.name),
                      ("robot_radius", "REAL", repr(float(robot_radius))),
                      ("start", "STRING", " ".join(f"{v:.6f}" for v in q[:d])),
                      ("goal", "STRING", " ".join(f"{v:.6f}" for v in q[d:]))]
            log_path = out / "logs" / f"query_{qi:03d}.log"
            errors += _run_query(session, qi, names, request, log_path, params)
            if log_path.exists():
                log_paths.append(log_path)
    finally:
        bar.close()
        ou.setLogLevel(old_level)
    records = [session.records[(qi, k)] for qi in ids for k in names if (qi, k) in session.records]
    return {"runs": records, "logs": log_paths, "errors": errors, "wall_time_s": time.perf_counter() - t_start,
            "instances": instances, "validator": validator}


def write_results(world: GridWorld, robot_radius: float, names: Sequence[str], queries: np.ndarray,
                  records: Sequence[RunRecord], experiments: Sequence[ExperimentLog], time_limit: float,
                  out_dir: str | os.PathLike, seed: int = 0, wall_time_s: float = math.nan,
                  extra_info: Optional[Mapping[str, Any]] = None, errors: Sequence[str] = (),
                  memory_limit_mb: float = DEFAULT_MEMORY_LIMIT_MB, plots: bool = True, validator=None) -> dict:
    """The results of a benchmark of ``names`` on all ``queries`` (records numbered ``0..n-1``) from its runs and
    its per-query experiments: the databases, ``map.log``, ``runs.json``, ``summary.json``/``.md`` and the plots
    (see :func:`run_benchmark` for the files); ``validator``: the benchmark's, which judges the reference paths of
    the quality figures (built when None). Returns ``{"summary", "runs", "files"}``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    queries = np.asarray(queries, float).reshape(-1, 2 * world.dim)
    names = list(names)
    records = list(records)
    errors = list(errors)
    files: dict[str, str] = {"logs": str(out / "logs")}
    db = logs_to_db(out / "benchmark.db", experiments) if experiments else None
    if db is not None:
        files["db"] = str(db)
        by_map = merge_experiments(world.name, experiments,
                                   [("map STRING", world.name), ("robot_radius REAL", repr(float(robot_radius))),
                                    ("queries INTEGER", str(len(queries)))])
        write_log(out / "map.log", by_map)
        files["map_db"] = str(logs_to_db(out / "benchmark_map.db", [by_map]))
    write_json(out / "runs.json", [r.to_dict() for r in records])
    files["runs"] = str(out / "runs.json")

    stats = bench_statistics(records, names, len(queries), time_limit)
    solved_by_all = common_queries(records, names, len(queries))
    ranges = success_by_range(world, robot_radius, queries, records, names)
    quality = quality_by_planner(world, robot_radius, queries, records, names, np.asarray(ranges["geodesic_m"]),
                                 validator)
    summary = {
        "config": {"map": world.name, "map_source": _portable_source(world.source), "n_queries": int(len(queries)),
                   "robot_radius": float(robot_radius), "time_limit": float(time_limit),
                   "memory_limit_mb": float(memory_limit_mb), "seed": int(seed), "planners": names,
                   "over_time_s": over_time_threshold(time_limit),
                   "ompl_planner_names": {k: f"geometric_{k}" for k in names}},
        "planners": stats,
        "by_range": ranges,
        "quality": quality,
        "n_queries_solved_by_all": len(solved_by_all),
        "wall_time_s": wall_time_s,
        "extra": dict(extra_info or {}),
        "errors": errors,
    }
    if plots:
        try:
            plot_dir = out / "plots"
            written = plot_distributions(records, names, plot_dir, time_limit)
            qp = plot_query(world, records, names, queries, plot_dir)
            files.update({p.stem: str(p) for p in written})
            if qp is not None:
                files["query_plot"] = str(qp)
        except Exception:  # noqa: BLE001  (plots must not lose the results)
            log.exception("plotting failed")
            errors.append("plotting failed (see log)")
    files["summary_json"] = str(out / "summary.json")
    files["summary_md"] = str(out / "summary.md")
    summary["files"] = {k: portable_path(v) for k, v in files.items()}  # a committed summary names no machine's folders
    write_json(out / "summary.json", summary)
    with atomic_write(out / "summary.md") as fh:
        fh.write(summary_markdown(summary))
    for k, s in stats.items():
        med = s["time"]["median"]
        log.info("%s: success %d/%d, median time %s", k, s["n_success"], len(queries),
                 "-" if med is None else f"{med:.4g} s")
    return {"summary": summary, "runs": records, "files": files}


def _portable_source(source: Optional[str]) -> Optional[str]:
    """A map's source as a result names it: a file by :func:`portable_path`, a description (a generated plan's
    ``fbnt_ompl.core.maps.floorplan seed=...``) as it is."""
    return portable_path(source) if source and os.path.exists(source) else source
