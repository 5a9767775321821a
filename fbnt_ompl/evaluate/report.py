"""Quality figures of a trained field: success rate, Eikonal residual, error against FMM travel times.

* :func:`success_rate` - seeded queries (:func:`fbnt_ompl.core.queries.sample_queries`), paths by
  :func:`~fbnt_ompl.descent.descent.extract_paths`, judged by the project's :class:`~fbnt_ompl.core.validate.Validator`.
* :func:`eikonal_residual` - mean ``| |grad T| S* - 1 |`` (Eikonal equation against the TSDF speed) at both ends of held-out pairs.
* :func:`fmm_relative_error` - ``|T - T_fmm| / T_fmm`` on seeded pairs grouped by goal; ``T_fmm`` from the
  project's one FMM solver (:func:`fbnt_ompl.core.geodesic.arrival_times`: the planning grid, cells where the robot does
  not fit masked, as the FMM baseline planner solves it) under the same speed model
  (:func:`~fbnt_ompl.field.speed.target_speed`).
"""

from __future__ import annotations

import logging
import time

import numpy as np
import torch

from fbnt_ompl.train.sampler import PairSampler
from fbnt_ompl.descent.descent import ClearanceGuard
from fbnt_ompl.descent.options import DescentOptions
from fbnt_ompl.descent.refine import PathRefiner
from fbnt_ompl.evaluate.diagnose import count_kinds, failure_kinds
from fbnt_ompl.evaluate.quality import Reference, bound_ratio, finite_quantile, path_quality
from fbnt_ompl.descent.subgoals import descend_or_chain, field_graph
from fbnt_ompl.field.fbnt import TimeField
from fbnt_ompl.field.speed import target_speed
from fbnt_ompl.core.geodesic import arrival_times, geodesic_lengths, read_times
from fbnt_ompl.core.queries import sample_free_points, sample_queries
from fbnt_ompl.core.validate import Validator
from fbnt_ompl.core.world import GridWorld

log = logging.getLogger(__name__)


RANGE_BINS = (0.0, 6.0, 12.0, 25.0, 50.0, np.inf)
"""Edges in metres of the geodesic-length bins success is reported in (0-6, 6-12, 12-25, 25-50, 50+ m)."""


def bin_label(lo: float, hi: float) -> str:
    """``'6-12'`` or ``'50+'`` for a bin of :data:`RANGE_BINS`."""
    return f"{lo:g}+" if not np.isfinite(hi) else f"{lo:g}-{hi:g}"


def by_range(ok: np.ndarray, lengths: np.ndarray, edges=RANGE_BINS) -> list[dict]:
    """Success per geodesic-length bin: ``[{'bin', 'queries', 'solved', 'success'}]`` (success None for an empty bin)."""
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (lengths >= lo) & (lengths < hi)
        k = int(m.sum())
        out.append({"bin": bin_label(lo, hi), "queries": k, "solved": int(ok[m].sum()),
                    "success": float(ok[m].mean()) if k else None})
    return out


def judge_queries(model: TimeField, world: GridWorld, q: np.ndarray, validator: Validator,
                  options: DescentOptions = DescentOptions.eq9(), graph=None) -> tuple:
    """Descend queries ``q [n, 2d]`` and judge them: ``(DescentResult with traces, verdicts, ok [n], kinds, seconds)``.

    A query is ok only when the field itself joined the ends (no straight-line repair) and the
    Validator accepts the path; ``kinds`` are :func:`~fbnt_ompl.evaluate.diagnose.failure_kind` (None = ok).
    ``graph`` (a :class:`~fbnt_ompl.descent.subgoals.SubgoalGraph`) chains the queries whose descent failed.
    """
    d = world.dim
    r = model.cfg.robot_radius
    cg = ClearanceGuard.from_world(world, r, options.guard, stride=options.stride) \
        if options.guard is not None else None
    fast = model.fast
    judged: dict = {}  # (query, path bytes) -> Verdict: each path is validated once

    def verdict(i: int, p: np.ndarray):
        key = (i, p.tobytes())
        if key not in judged:
            judged[key] = validator(p, q[i, :d], q[i, d:])
        return judged[key]

    t0 = time.perf_counter()
    refiner = PathRefiner.from_world(world, r, model.cfg.speed, options.guard) if options.refine else None
    res = descend_or_chain(fast, world, r, cg, graph if options.subgoals else None, q[:, :d], q[:, d:], options,
                           keep_traces=True, is_valid=lambda i, p: verdict(i, p).valid,
                           is_clear=lambda p: validator(p).valid, refiner=refiner)
    dt = time.perf_counter() - t0
    verdicts = [verdict(i, p) for i, p in enumerate(res.paths)]
    ok = np.array([vd.valid and c for vd, c in zip(verdicts, res.converged)], bool)
    kinds = failure_kinds(model, world, res, [vd.valid for vd in verdicts])
    return res, verdicts, ok, kinds, dt


def success_rate(model: TimeField, world: GridWorld, n: int = 100, seed: int = 0,
                 validator: Validator | None = None, options: DescentOptions = DescentOptions.eq9(),
                 queries: np.ndarray | None = None, lengths: np.ndarray | None = None, graph=None,
                 reference=None) -> dict:
    """Fraction of ``n`` seeded queries whose descent path the Validator accepts, with timings.

    ``options`` are the descent's aids (default: eq. 9 alone); ``graph`` gives the subgoal chains of queries
    whose descent failed (as the planner does) when ``options.subgoals`` is on. ``queries``
    (``[n, 2d]``) replaces the seeded sample; with ``lengths`` (their geodesic lengths in metres,
    :func:`~fbnt_ompl.core.geodesic.geodesic_lengths`) the result also holds success per range bin.
    The per-query verdicts are under ``ok`` (bool list) and ``kinds`` (the failure kind of each query or None).
    With ``reference`` (a :class:`~fbnt_ompl.evaluate.quality.Reference` of the same queries) the result also holds
    the paths' ``quality`` (:func:`~fbnt_ompl.evaluate.quality.path_quality`).
    """
    r = model.cfg.robot_radius
    v = validator or Validator(world, r)
    q = sample_queries(world, r, n, seed=seed, collision=v.collision) if queries is None else queries
    n = len(q)
    res, verdicts, ok, kinds, dt = judge_queries(model, world, q, v, options, graph)
    reasons: dict[str, int] = {}
    for vd, conv in zip(verdicts, res.converged):
        if not (vd.valid and conv):
            key = "not converged" if not conv else vd.reason.split(" at ")[0].split(" [")[0]
            reasons[key] = reasons.get(key, 0) + 1
    out = {"queries": n, "seed": seed, "guard": options.guard, "fallback": options.fallback, "follow": options.follow,
           "subgoals": graph is not None and options.subgoals, "chained": int((res.mode == 4).sum()),
           "refine": options.refine, "refined": int(res.refined.sum()),
           "success": float(ok.mean()) if n else 0.0, "solved": int(ok.sum()),
           "converged": int(res.converged.sum()),
           "mean_length_m": float(np.mean([vd.length for vd, o in zip(verdicts, ok) if o])) if ok.any() else None,
           "descent_s": dt, "failures": reasons, "failure_kinds": count_kinds(kinds), "ok": ok.tolist(),
           "kinds": kinds}
    if lengths is not None:
        out["by_range"] = by_range(ok, np.asarray(lengths, float))
    if reference is not None:
        out["quality"] = path_quality(world, r, model.cfg.speed, res.paths, ok, reference, v)
    return out


def eikonal_residual(model: TimeField, world: GridWorld, n: int = 2000, seed: int = 12345) -> dict:
    """Mean ``| |grad T| S* - 1 |`` at both ends of ``n`` held-out pairs (all ends, and ends where the robot fits)."""
    s = PairSampler(world, model.dec, model.cfg, seed=seed)
    b = s.batch(n, dtype=torch.float64)
    q = torch.cat([b.qs, b.qg]).numpy()
    other = torch.cat([b.qg, b.qs]).numpy()
    star = torch.cat([b.ss, b.sg]).numpy()
    _, g = model.time_and_grad(q, other)
    res = np.abs(np.linalg.norm(g, axis=1) * star - 1)
    fits = world.distance(q) >= model.cfg.robot_radius
    return {"pairs": n, "seed": seed, "mean": float(res.mean()), "median": float(np.median(res)),
            "mean_where_robot_fits": float(res[fits].mean()) if fits.any() else None}


def fmm_relative_error(model: TimeField, world: GridWorld, n_pairs: int = 200, n_goals: int = 20,
                       seed: int = 0) -> dict:
    """Relative error of T against FMM on ``n_pairs`` seeded pairs, ``n_pairs / n_goals`` starts per goal (pairs
    the robot-sized FMM does not join are left out)."""
    r = model.cfg.robot_radius
    rng = np.random.default_rng(seed)
    labels = world.planning_grid(r).components(r + world.resolution)  # the grid sample_free_points draws on
    goals, glab = sample_free_points(world, r, n_goals, rng, labels=labels)
    per = int(np.ceil(n_pairs / n_goals))
    pts, lab = sample_free_points(world, r, 20 * n_pairs, rng, labels=labels)
    t0 = time.perf_counter()
    pred, ref = [], []
    for g, lg in zip(goals, glab):
        cand = pts[(lab == lg) & (np.linalg.norm(pts - g, axis=1) > 0.5)][:per]
        if len(cand) == 0:
            continue
        grid, tt = arrival_times(world, r, g, speed=lambda sd: target_speed(sd, r, model.cfg.speed))
        ref.append(read_times(grid, tt, cand))
        pred.append(model.time_and_grad(cand, np.repeat(g[None], len(cand), 0))[0])
    pred_a, ref_a = np.concatenate(pred)[:n_pairs], np.concatenate(ref)[:n_pairs]
    keep = np.isfinite(ref_a) & (ref_a > 0)  # pairs the robot-sized FMM joins
    pred_a, ref_a = pred_a[keep], ref_a[keep]
    rel = np.abs(pred_a - ref_a) / ref_a
    return {"pairs": int(len(rel)), "goals": n_goals, "seed": seed, "mean": float(rel.mean()),
            "median": float(np.median(rel)), "p90": float(np.quantile(rel, 0.9)), "fmm_s": time.perf_counter() - t0}


def full_report(model: TimeField, world: GridWorld, train_result=None, n_queries: int = 100, query_seed: int = 0,
                fmm_pairs: int = 200, graph=None, chains: bool = True, quality: bool = False) -> dict:
    """Parameter count, subdomains kept, training time and all quality figures as one dict.

    ``graph``: the field's :class:`~fbnt_ompl.descent.subgoals.SubgoalGraph` (built here when None); ``chains``
    False leaves out the planner's figure with subgoal chains (``success_guarded``) and the graph. ``quality``
    adds, on the same queries, each descent's path quality against FMM's time-optimal path and ``bound``, T / the
    optimal travel time (:mod:`fbnt_ompl.evaluate.quality`; one FMM solve per query).
    """
    rep = {"map": world.name, "robot_radius": model.cfg.robot_radius, "parameters": model.n_params(),
           "subdomains_kept": model.dec.n_sub, "subdomain_grid": model.dec.counts.tolist()}
    if train_result is not None:
        rep.update({"train_s": round(train_result.seconds, 2), "cpu_s": round(train_result.cpu_s, 2),
                    "epochs": train_result.epochs,
                    "steps": train_result.steps, "best_loss": train_result.best_loss,
                    "pairs_per_s": round(train_result.pairs_per_s, 1), "interrupted": train_result.interrupted,
                    "rollbacks": train_result.rollbacks, "mined_s": round(train_result.mined_s, 2)})
        if getattr(train_result, "workers", 1) > 1:
            rep["workers"] = train_result.workers
        if getattr(train_result, "held_out", None):
            rep["held_out"] = [round(v, 6) for v in train_result.held_out]
            rep["stopped_early"] = train_result.stopped_early
    rep["eikonal_residual"] = eikonal_residual(model, world)
    if fmm_pairs:
        rep["fmm_relative_error"] = fmm_relative_error(model, world, n_pairs=fmm_pairs)
    if n_queries:
        r = model.cfg.robot_radius
        v = Validator(world, r)  # shared by both rates: the same queries, judged alike
        q = sample_queries(world, r, n_queries, seed=query_seed, collision=v.collision)
        d = world.dim
        lengths = geodesic_lengths(world, r, q[:, :d], q[:, d:])
        ref = None
        if quality:
            ref = Reference.build(world, r, model.cfg.speed, q, v, lengths)
            rep["bound"] = bound_ratio(model.time_and_grad(q[:, :d], q[:, d:])[0], ref)
            rep["fmm_path"] = {"solved": int(np.isfinite(ref.fmm_time).sum()),
                               "time_ratio_optimum": finite_quantile(ref.fmm_time / ref.optimal_time, 0.5),
                               "clearance_median_m": finite_quantile(ref.fmm_clearance, 0.5)}
        rep["success"] = success_rate(model, world, seed=query_seed, validator=v, queries=q, lengths=lengths,
                                      reference=ref)
        rep["success_field"] = success_rate(model, world, seed=query_seed, validator=v, queries=q, lengths=lengths,
                                            options=DescentOptions.field_only(), reference=ref)
        rep["geodesic_m"] = [round(float(x), 3) for x in lengths]
        if not chains:
            return rep
        if graph is None:
            graph = field_graph(model, world)
        rep["subgoal_graph"] = {"nodes": len(graph.nodes), "edges": len(graph.edges), "build_s": round(graph.build_s, 2)}
        rep["success_guarded"] = success_rate(model, world, seed=query_seed, validator=v, queries=q, lengths=lengths,
                                              options=DescentOptions(), graph=graph, reference=ref)
        rep["success_unrefined"] = success_rate(model, world, seed=query_seed, validator=v, queries=q,
                                                lengths=lengths, options=DescentOptions(refine=False), graph=graph,
                                                reference=ref)
    return rep


def format_ranges(rows: list[dict]) -> str:
    """``0-6 m 98% (50) | 6-12 m 90% (61) | ...`` for :func:`by_range` rows (``-`` for an empty bin)."""
    return " | ".join(f"{r['bin']} m " + (f"{100 * r['success']:.0f}% ({r['queries']})" if r["queries"] else "-")
                      for r in rows)


def format_report(rep: dict) -> str:
    """Human-readable lines of :func:`full_report`."""
    lines = [f"map {rep['map']}  robot radius {rep['robot_radius']} m",
             f"parameters {rep['parameters']}  subdomains kept {rep['subdomains_kept']} of grid "
             f"{'x'.join(map(str, rep['subdomain_grid']))}"]
    if "epochs" in rep:
        lines.append(f"training {rep['train_s']:.1f} s, {rep['epochs']} epochs, {rep['steps']} steps, "
                     f"{rep['pairs_per_s']:.0f} pairs/s, best loss {rep['best_loss']:.4f}"
                     + (f", {rep['mined_s']:.1f} s of it mining descents" if rep.get("mined_s") else "")
                     + (f", on {rep['workers']} workers ({rep['cpu_s']:.0f} CPU s)" if rep.get("workers") else "")
                     + (" (interrupted)" if rep.get("interrupted") else ""))
    elif rep.get("train_s") is not None:
        lines.append(f"training {rep['train_s']:.1f} s")
    e = rep["eikonal_residual"]
    lines.append(f"Eikonal residual | |grad T| S* - 1 |: mean {e['mean']:.3f}, median {e['median']:.3f} "
                 f"on {e['pairs']} held-out pairs")
    if "fmm_relative_error" in rep:
        f = rep["fmm_relative_error"]
        lines.append(f"T vs FMM relative error: mean {f['mean']:.3f}, median {f['median']:.3f}, p90 {f['p90']:.3f} "
                     f"on {f['pairs']} pairs")
    if "subgoal_graph" in rep:
        sg = rep["subgoal_graph"]
        lines.append(f"subgoal graph {sg['nodes']} nodes, {sg['edges']} edges, built in {sg['build_s']:.1f} s")
    for key in ("success", "success_field", "success_unrefined", "success_guarded"):
        if key not in rep:
            continue
        s = rep[key]
        how = "eq. 9 descent" if s.get("guard") is None else f"eq. 9 + clearance guard {s['guard']} m"
        how += " + one-sided fallback" if s.get("fallback") else ""
        how += " + boundary following" if s.get("follow") else ""
        how += f" + subgoal chains ({s.get('chained', 0)} chained)" if s.get("subgoals") else ""
        how += f" + refinement ({s.get('refined', 0)} refined)" if s.get("refine") else ""
        lines.append(f"success ({how}) {s['solved']}/{s['queries']} = {100 * s['success']:.1f}% validator-valid "
                     f"(converged {s['converged']}, descent {s['descent_s']:.1f} s)"
                     + (f", failures {s['failures']}" if s["failures"] else ""))
        if s.get("failure_kinds") and s["solved"] < s["queries"]:
            lines.append("  failure kinds: " + ", ".join(f"{k} {v}" for k, v in s["failure_kinds"].items()))
        if s.get("by_range"):
            lines.append("  by geodesic length: " + format_ranges(s["by_range"]))
    return "\n".join(lines)
