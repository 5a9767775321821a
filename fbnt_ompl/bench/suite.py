"""``fbnt-ompl bench`` and ``fbnt-ompl demo``: build the named planners on one SimpleSetup and benchmark them.

A planner spec is a name from :data:`fbnt_ompl.planners.PLANNERS`, optionally with a heuristic for
the asymptotically optimal ones: ``aitstar+fbnt``, ``bitstar+euclidean``, ``lazyprmstar+fbnt``;
``fbnt+repair`` is the learned planner with RRTConnect repair of invalid stretches.
"""

from __future__ import annotations

import logging
from typing import Optional, Sequence

import numpy as np

from fbnt_ompl.errors import InputError
from fbnt_ompl.queries import check_queries
from fbnt_ompl.ompl_setup import make_simple_setup
from fbnt_ompl.planners import PLANNERS, make_planner
from fbnt_ompl.planning import (LEARNED_HEURISTIC_PLANNERS, OPTIMISING, apply_heuristic_rules, make_objective,
                                seed_ompl, warm_up_roadmap)
from fbnt_ompl.world import GridWorld

log = logging.getLogger(__name__)


def parse_specs(text: str) -> list[tuple[str, str]]:
    """``"fbnt,aitstar+fbnt"`` -> ``[("fbnt", "euclidean"), ("aitstar", "fbnt")]`` (name, heuristic or "repair")."""
    out = []
    for item in [t.strip() for t in text.split(",") if t.strip()]:
        name, _, heuristic = item.partition("+")
        heuristic = heuristic or "euclidean"
        if name == "fbnt" and heuristic == "repair":
            out.append((name, heuristic))
            continue
        if name not in PLANNERS:
            raise InputError(f"planner {name!r} in --planners: expected one of {', '.join(PLANNERS)}")
        if heuristic not in ("euclidean", "fbnt"):
            raise InputError(f"heuristic {heuristic!r} in '{item}': expected 'euclidean' or 'fbnt'")
        if heuristic == "fbnt" and name not in LEARNED_HEURISTIC_PLANNERS:
            raise InputError(f"'{item}': the learned heuristic applies only to {', '.join(LEARNED_HEURISTIC_PLANNERS)}")
        out.append((name, heuristic))
    if not out:
        raise InputError("--planners is empty")
    if len({f"{n}+{h}" for n, h in out}) != len(out):
        raise InputError(f"--planners {text!r} names a planner twice")
    return out


def run_suite(world: GridWorld, robot_radius: float, specs: Sequence[tuple[str, str]], queries: np.ndarray,
              time_limit: float, out_dir: str, seed: int = 0, model_path: Optional[str] = None, force: bool = False,
              progress: bool = True, heuristic_scale=1.0, roadmap_warmup: int = 5, objective: str = "length") -> dict:
    """Benchmark ``specs`` on ``queries`` (see :func:`fbnt_ompl.bench.runner.run_benchmark`); returns its result.

    ``heuristic_scale`` is a factor on the learned heuristic or ``"auto"`` (calibrated on held-out pairs);
    ``objective`` (``length`` or ``time``) is what the optimising planners minimise.
    """
    from fbnt_ompl.bench.runner import run_benchmark

    seed_ompl(seed)
    model, extra = None, {}
    if any(n == "fbnt" or h == "fbnt" for n, h in specs):
        if model_path is None:
            raise InputError("planner fbnt (or a +fbnt heuristic) needs --model MODEL.pt")
        from fbnt_ompl.planners.fbnt import load_model

        model = load_model(model_path, world, robot_radius, force=force)
        info = model.meta.get("extra", {})
        train_s = info.get("train_s", info.get("report", {}).get("train_s"))
        if train_s is not None:
            extra["FBNT training time [s]"] = round(float(train_s), 1)
        extra["FBNT parameters"] = model.n_params()
    if heuristic_scale == "auto" and model is not None:
        from fbnt_ompl.objectives import calibrate_scale

        heuristic_scale = calibrate_scale(model, world, robot_radius, seed=seed, objective=objective)
        extra["learned heuristic scale (calibrated)"] = round(heuristic_scale, 3)
    ss = make_simple_setup(world, robot_radius)
    check_queries(world, ss.fbnt_collision, np.asarray(queries, float))
    instances = {}
    for name, heuristic in specs:
        key = name if heuristic == "euclidean" else f"{name}+{heuristic}"
        options = {}
        if name in OPTIMISING:
            options["objective"] = make_objective(ss, heuristic, model, heuristic_scale, name, objective)
        if name == "fbnt":
            options["model"] = model
            options["repair"] = heuristic == "repair"
        planner = make_planner(name, ss, **options)
        apply_heuristic_rules(planner, name, heuristic)
        t = warm_up_roadmap(ss, planner, roadmap_warmup, time_limit, seed)
        if t > 0:
            extra[f"{key} roadmap build [s]"] = round(t, 3)
            extra[f"{key} roadmap milestones"] = int(planner.milestoneCount())
        instances[key] = planner
    extra["objective of the optimising planners"] = objective
    return run_benchmark(world, robot_radius, {k: (lambda si, p=p: p) for k, p in instances.items()}, queries,
                         time_limit, out_dir, seed=seed, ss=ss, progress=progress, extra_info=extra)
