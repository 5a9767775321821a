"""``+refine`` for every planner: the fbnt planner's refiner inside the solve, never a slower or invalid path than
the one it was given, its settings logged; ``+raw`` only for the field planners."""

from __future__ import annotations

import numpy as np
import pytest

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.queries import sample_queries
from fbnt_ompl.descent.refine import PathRefiner
from fbnt_ompl.field.checkpoint import save_field
from fbnt_ompl.ompl.registry import FIELD_PLANNERS, PLANNERS
from fbnt_ompl.ompl.scene import PlannerSpec, Scene
from fbnt_ompl.ompl.session import reseed_ompl
from fbnt_ompl.ompl.planners import plan_query

R = 0.1


@pytest.fixture(scope="module")
def scene(trained_room, trained_baselines, tmp_path_factory):
    world, model = trained_room
    folder = tmp_path_factory.mktemp("refine_models")
    paths = []
    for name, m in (("fbnt", model), *trained_baselines.items()):
        paths.append(folder / f"{name}.pt")
        save_field(paths[-1], m, world)
    return Scene.build(world, R, model=[str(p) for p in paths])


@pytest.mark.parametrize("name", PLANNERS)
def test_refine_never_returns_a_slower_or_invalid_path_than_its_input(scene, name, monkeypatch):
    calls = []
    original = PathRefiner.refine

    def recorded(self, path, is_valid):
        out = original(self, path, is_valid)
        calls.append((self, np.array(path, float), np.array(out, float)))
        return out

    monkeypatch.setattr(PathRefiner, "refine", recorded)
    spec = PlannerSpec(name, refine=True)
    assert spec.key == f"{name}+refine"
    reseed_ompl(0, "build", spec.key)
    planner = spec.build(scene)
    scene.ss.setPlanner(planner)
    if name not in FIELD_PLANNERS:
        assert {"refine_spacing", "refine_iterations", "refine_stages", "refine_limit"} <= set(planner.settings())
    solved = 0
    for q in sample_queries(scene.world, R, 4, seed=8):
        got = plan_query(scene.ss, q[:2], q[2:], 2.0)
        if got["status"] == 6:  # exact: the refined path, judged by the validator
            solved += 1
            assert scene.validator(got["path"], q[:2], q[2:]).valid
    assert solved >= 2, solved
    assert calls, "the refiner never ran"
    for refiner, given, out in calls:
        if out is given or np.array_equal(out, given):
            continue
        assert refiner.time(out) <= refiner.time(given) + 1e-9
        if name not in FIELD_PLANNERS:  # the field planners refine pieces of their descent; the others whole paths
            assert scene.validator(out, given[0], given[-1]).valid


def test_raw_is_for_the_field_planners_only_and_plan_refine_reaches_every_planner():
    assert PlannerSpec("fbnt", refine=False).key == "fbnt+raw"
    with pytest.raises(InputError, match=r"\+raw is for the field planners"):
        PlannerSpec("rrtconnect", refine=False).check()
    from fbnt_ompl.bench.suite import parse_specs

    specs = parse_specs("bitstar+fbnt+refine,fmm,fbnt+raw", refine=True)
    assert [(s.name, s.heuristic, s.refine) for s in specs] == [("bitstar", "fbnt", True), ("fmm", "euclidean", True),
                                                                ("fbnt", "euclidean", False)]
    with pytest.raises(InputError, match="expected NAME"):
        parse_specs("rrtconnect+refine+raw")


def test_a_planner_and_its_refined_variant_draw_the_same_seeds():
    from fbnt_ompl.ompl.registry import sampling_key

    assert sampling_key("rrtconnect+refine") == sampling_key("rrtconnect") == "rrtconnect"
    assert sampling_key("fbnt+raw") == sampling_key("fbnt") == "fbnt"
    assert sampling_key("bitstar+fbnt+refine") == "bitstar+fbnt"
    assert sampling_key("fbnt+repair") == "fbnt+repair"  # repair is another planner, not a refinement
