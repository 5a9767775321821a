"""Print the figures that the tests on trained fields assert, to choose and check their thresholds' margins.

For the committed fixtures (default), or for fields trained now by the same recipes with other seeds, so that
a threshold is chosen with a margin that holds for other trainings too (a checkpoint re-made on another CPU)::

    .venv/bin/python scripts/measure_fixture_margins.py                 # the committed checkpoints
    .venv/bin/python scripts/measure_fixture_margins.py --seeds 1 2 3   # fresh trainings, seeds 1-3

Run it under other kernels and thread counts too (``ATEN_CPU_CAPABILITY=default``, ``NUMBA_CPU_NAME=generic``,
``--threads 2``): the descent on a fixed checkpoint must give the same counts.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

TESTS = Path(__file__).resolve().parents[1] / "tests"
sys.path[:0] = [str(TESTS), str(TESTS / "ompl" / "planners"), str(TESTS / "field")]

from helpers import RECIPES, load_fixture  # noqa: E402


def field(name: str, seed: int | None):
    """(world, model) of fixture ``name``: the committed one (``seed`` None) or trained now with ``seed``."""
    if seed is None:
        return load_fixture(name)
    from fbnt_ompl.train.trainer import train

    make_world, make_config = RECIPES[name]
    cfg = make_config()
    cfg.train.seed = cfg.model.seed = seed  # what 'fbnt-ompl train --seed' sets
    torch.manual_seed(seed)
    world = make_world()
    return world, train(world, cfg, progress=False)[0]


def planner_counts(seed: int | None) -> dict:
    """tests/ompl/planners/test_fbnt.py and test_baselines.py: exact solves of the open room's seeded queries."""
    from test_fbnt import R, _count_exact

    from fbnt_ompl.descent.options import DEFAULT_GUARD
    from fbnt_ompl.ompl.setup import make_simple_setup
    from fbnt_ompl.ompl.planners.fbnt import FBNTPlanner
    from fbnt_ompl.core.queries import sample_queries

    world, model = field("open_room_fbnt", seed)
    q = sample_queries(world, R, 60, seed=5)
    ss = make_simple_setup(world, R)
    si = ss.getSpaceInformation()
    out = {"default /60": _count_exact(ss, FBNTPlanner(si, model, world=world, robot_radius=R), world, q)}
    for guard, key in ((DEFAULT_GUARD, "guard on /60"), (None, "guard off /60")):
        out[key] = _count_exact(ss, FBNTPlanner(si, model, world=world, robot_radius=R, guard=guard, subgoals=False,
                                                follow=0), world, q)
    for fallback, key in ((True, "fallback on /60"), (False, "fallback off /60")):
        out[key] = _count_exact(ss, FBNTPlanner(si, model, fallback=fallback), world, q)
    return out


def baseline_counts(seed: int | None) -> dict:
    """tests/ompl/planners/test_baselines.py: valid solves of 12 seeded queries by the NTFields and P-NTFields
    planners."""
    from fbnt_ompl.ompl import ob
    from fbnt_ompl.ompl.setup import path_to_array, to_state
    from fbnt_ompl.core.queries import sample_queries
    from fbnt_ompl.ompl.scene import PlannerSpec, Scene

    out = {}
    for method in ("ntfields", "pntfields"):
        world, model = field(f"open_room_{method}", seed)
        scene = Scene.build(world, 0.1, model=model)
        scene.ss.setPlanner(PlannerSpec(method).build(scene))
        space, valid = scene.ss.getStateSpace(), 0
        for q in sample_queries(world, 0.1, 12, seed=4):
            scene.ss.clear()
            scene.ss.setStartAndGoalStates(to_state(space, q[:2]), to_state(space, q[2:]))
            if scene.ss.solve(5.0).getStatus() == ob.PlannerStatus.EXACT_SOLUTION:
                valid += scene.validator(path_to_array(scene.ss.getSolutionPath(), 2), q[:2], q[2:]).valid
        out[f"{method} /12"] = valid
    return out


def rooms_figures(seed: int | None) -> dict:
    """tests/train/test_rooms_training.py: success by range bin and with boundary following."""
    from fbnt_ompl.descent.options import DescentOptions
    from fbnt_ompl.evaluate.report import success_rate
    from fbnt_ompl.core.geodesic import geodesic_lengths
    from fbnt_ompl.core.queries import sample_queries
    from fbnt_ompl.core.validate import Validator

    world, model = field("rooms_default", seed)
    r = model.cfg.robot_radius
    v = Validator(world, r)
    q = sample_queries(world, r, 60, seed=0, collision=v.collision)
    lengths = geodesic_lengths(world, r, q[:, :2], q[:, 2:])
    s = success_rate(model, world, validator=v, queries=q, lengths=lengths, options=DescentOptions.field_only())
    out = {"rooms success": round(s["success"], 3),
           "rooms bins (>= 5 queries)": [f"{b['solved']}/{b['queries']}" for b in s["by_range"] if b["queries"] >= 5]}
    q = sample_queries(world, r, 60, seed=1, collision=v.collision)
    off = success_rate(model, world, validator=v, queries=q, options=DescentOptions(follow=0, subgoals=False))
    on = success_rate(model, world, validator=v, queries=q, options=DescentOptions.field_only())
    out["rooms following on/off /60"] = f"{on['solved']}/{off['solved']}"
    return out


def room_against_fmm(seed: int | None) -> dict:
    """tests/field/test_reference.py::test_room_field_against_fmm: relative error and correlation with FMM."""
    from test_reference import _fmm_times

    from fbnt_ompl.field.speed import target_speed
    from fbnt_ompl.core.queries import sample_queries

    world, model = field("open_room_fbnt", seed)
    grid = world.planning_grid(0.1)
    speed = target_speed(grid.signed_distance_grid, 0.1, model.cfg.speed)
    q = sample_queries(world, 0.1, 40, seed=3)
    ref = _fmm_times(grid, speed, ~grid.robot_free_mask(0.1), q[:, :2], q[:, 2:])
    t = model.time_and_grad(q[:, :2], q[:, 2:])[0]
    rel = np.abs(t - ref) / ref
    return {"room |T-FMM|/FMM median": round(float(np.median(rel)), 3),
            "room corr": round(float(np.corrcoef(t, ref)[0, 1]), 3)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="*", default=None, help="train fresh fields with these seeds")
    ap.add_argument("--threads", type=int, default=1, help="torch threads while planning")
    args = ap.parse_args()
    from fbnt_ompl.ompl import set_log_level

    set_log_level("error")
    for seed in args.seeds if args.seeds else [None]:
        torch.set_num_threads(args.threads)
        figures = {}
        for part in (planner_counts, baseline_counts, rooms_figures, room_against_fmm):
            figures.update(part(seed))
            torch.set_num_threads(args.threads)  # training sets one thread
        print(f"{'committed' if seed is None else f'seed {seed}'}: " + "; ".join(f"{k} {v}" for k, v in figures.items()),
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
