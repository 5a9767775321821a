"""``fbnt-ompl bench`` and ``fbnt-ompl demo``: build the named planners on one SimpleSetup and benchmark them.

A planner spec is a name from :data:`fbnt_ompl.ompl.planners.PLANNERS`, optionally with a heuristic for
the asymptotically optimal ones: ``aitstar+fbnt``, ``bitstar+euclidean``, ``lazyprmstar+fbnt``;
``fbnt+repair`` is the learned planner with RRTConnect repair of invalid stretches. ``+refine`` refines any
planner's exact solutions inside its solve (``rrtconnect+refine``, ``gridastar+refine``); ``fbnt+raw`` is the
field planner without its own refinement. A planner that builds a grid or roadmap once per map reports its build
time beside the planning times (LazyPRM's roadmap, ``gridastar``'s costmap).
"""

from __future__ import annotations

import logging
from typing import Optional, Sequence

import numpy as np

from fbnt_ompl.bench.settings import BenchSettings
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.ompl.registry import PLANNER_NAMES, RAW, REFINE, sampling_key
from fbnt_ompl.ompl.session import reseed_ompl, seed_ompl, warm_up_roadmap
from fbnt_ompl.ompl.scene import PlannerSpec, Scene
from fbnt_ompl.core.world import GridWorld

log = logging.getLogger(__name__)


def parse_specs(text: str, objective: str = "length", refine: Optional[bool] = None) -> list[PlannerSpec]:
    """``"fbnt,aitstar+fbnt,rrtconnect+refine"`` -> ``[PlannerSpec("fbnt"), PlannerSpec("aitstar", "fbnt"),
    PlannerSpec("rrtconnect", refine=True)]``: after the name, a heuristic or ``repair``, and ``refine`` (or ``raw``
    for a field planner); each with ``objective``; ``refine`` (``bench --refine``): every planner without its own
    ``+refine`` / ``+raw`` gets it."""
    out = []
    for item in [t.strip() for t in text.split(",") if t.strip()]:
        name, *parts = item.split("+")
        own = [p for p in parts if p in (REFINE, RAW)]
        rest = [p for p in parts if p not in (REFINE, RAW)]
        if len(own) > 1 or len(rest) > 1:
            raise InputError(f"'{item}' in --planners: expected NAME[+HEURISTIC][+{REFINE}]")
        refined = (own[0] == REFINE) if own else refine
        spec = PlannerSpec(name, rest[0] if rest else "euclidean", objective, refine=refined)
        try:
            spec.check()
        except InputError as exc:
            raise InputError(f"'{item}' in --planners: {exc}") from None
        out.append(spec)
    if not out:
        raise InputError("--planners is empty")
    if len({s.key for s in out}) != len(out):
        raise InputError(f"--planners {text!r} names a planner twice")
    return out


def training_key(method: str) -> str:
    """The summary's ``extra`` row of the training time of the field of ``method``: ``FBNT training time [s]``."""
    return f"{PLANNER_NAMES[method]} training time [s]"


def run_suite(world: GridWorld, robot_radius: float, specs: Sequence[PlannerSpec], queries: np.ndarray,
              time_limit: float, out_dir: str, seed: int = BenchSettings.seed, model_path: Optional[str] = None,
              force: bool = False, progress: bool = True, heuristic_scale=BenchSettings.heuristic_scale,
              roadmap_warmup: int = BenchSettings.roadmap_warmup, collision=None) -> dict:
    """Benchmark ``specs`` on ``queries`` in one :class:`~fbnt_ompl.ompl.scene.Scene` (see
    :func:`fbnt_ompl.bench.runner.run_benchmark`); returns its result. The settings are those of
    :class:`~fbnt_ompl.bench.settings.BenchSettings` (with its defaults).

    ``model_path``: a checkpoint, or a list of them (one per representation the field planners need).
    ``heuristic_scale`` is a factor on the learned heuristic or ``"auto"`` (calibrated on held-out pairs, once
    per objective); ``collision`` an FCL model of the world already built (the one the queries were sampled with).
    """
    from fbnt_ompl.bench.runner import run_benchmark

    scene, instances, extra = prepare_suite(world, robot_radius, specs, queries, time_limit, seed, model_path, force,
                                            heuristic_scale, roadmap_warmup, collision)
    return run_benchmark(world, robot_radius, {k: (lambda si, p=p: p) for k, p in instances.items()}, queries,
                         time_limit, out_dir, seed=seed, scene=scene, progress=progress, extra_info=extra)


def run_suite_shard(world: GridWorld, robot_radius: float, specs: Sequence[PlannerSpec], queries: np.ndarray,
                    query_ids: Sequence[int], time_limit: float, out_dir: str, seed: int = BenchSettings.seed,
                    model_path: Optional[str] = None, heuristic_scale=BenchSettings.heuristic_scale,
                    roadmap_warmup: int = BenchSettings.roadmap_warmup) -> dict:
    """The runs of :func:`run_suite` on some of its queries (``queries [k, 2d]``, numbered ``query_ids`` in the whole
    benchmark): the same runs the whole benchmark makes of them (see :func:`fbnt_ompl.ompl.session.reseed_ompl`).
    Planners that keep a roadmap across queries give those runs only when the shard holds every query, in order.
    Returns :func:`fbnt_ompl.bench.runner.run_queries`' result with ``extra`` (training times, roadmap builds)."""
    from fbnt_ompl.bench.runner import run_queries

    scene, instances, extra = prepare_suite(world, robot_radius, specs, queries, time_limit, seed, model_path, False,
                                            heuristic_scale, roadmap_warmup, None)
    ran = run_queries(world, robot_radius, {k: (lambda si, p=p: p) for k, p in instances.items()}, queries,
                      time_limit, out_dir, seed=seed, scene=scene, progress=False, query_ids=query_ids)
    ran["extra"] = extra
    return ran


def prepare_suite(world: GridWorld, robot_radius: float, specs: Sequence[PlannerSpec], queries: np.ndarray,
                  time_limit: float, seed: int, model_path, force: bool, heuristic_scale, roadmap_warmup: int,
                  collision) -> tuple[Scene, dict, dict]:
    """The scene, the planners (built and warmed up; OMPL reseeded per planner, so each is built the same
    whichever others are built with it) and the summary's extra rows of :func:`run_suite`."""
    seed_ompl(seed)
    needs_model = any(spec.needs_model for spec in specs)
    if needs_model and not model_path:
        raise InputError("the field planners (fbnt, ntfields, pntfields) and the +fbnt heuristic need --model MODEL.pt")
    scene = Scene.build(world, robot_radius, model=model_path if needs_model else None, force=force,
                        collision=collision)
    scene.check_queries(queries)
    extra = {}
    for method, model in scene.models.items():
        name = PLANNER_NAMES[method]
        info = (getattr(model, "meta", None) or {}).get("extra", {})
        train_s = info.get("train_s", info.get("report", {}).get("train_s"))
        if train_s is not None:
            extra[training_key(method)] = round(float(train_s), 1)
        extra[f"{name} parameters"] = model.n_params()
    instances = {}
    for spec in specs:
        reseed_ompl(seed, "build", sampling_key(spec.key))
        planner = spec.build(scene, heuristic_scale, seed)
        t = warm_up_roadmap(scene, planner, roadmap_warmup, time_limit, seed)
        if t > 0:
            extra[f"{spec.key} roadmap build [s]"] = round(t, 3)
            extra[f"{spec.key} roadmap milestones"] = int(planner.milestoneCount())
        if hasattr(planner, "costmap"):  # built once per map, like a roadmap, outside the planning times
            extra[f"{spec.key} costmap build [s]"] = round(planner.build_s, 3)
        instances[spec.key] = planner
    for objective, scale in scene.scales.items():
        extra[f"learned heuristic scale (calibrated, {objective})"] = round(scale, 3)
    extra["objective of the optimising planners"] = ", ".join(sorted({s.objective for s in specs}))
    return scene, instances, extra
