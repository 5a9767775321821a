"""The NTFields and P-NTFields planners: the same descent planner over a single-network field, inside
SimpleSetup and Benchmark, judged by the validator; a field of one method is refused by another's planner."""

from __future__ import annotations

import pytest

from fbnt_ompl.ompl import ob
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.checkpoint import save_field
from fbnt_ompl.ompl.setup import path_to_array, to_state
from fbnt_ompl.ompl.planners import make_planner
from fbnt_ompl.core.queries import sample_queries
from fbnt_ompl.ompl.scene import PlannerSpec, Scene

R = 0.1


@pytest.mark.parametrize("method", ["ntfields", "pntfields"])
def test_planner_solves_seeded_queries_judged_by_the_validator(trained_room, trained_baselines, method):
    model = trained_baselines[method]
    world = trained_room[0]  # the open room the baselines were trained on too
    scene = Scene.build(world, R, model=model)
    planner = PlannerSpec(method).build(scene)
    assert planner.getName() == {"ntfields": "NTFields", "pntfields": "PNTFields"}[method]
    assert planner.settings()["method"] == method
    scene.ss.setPlanner(planner)
    space = scene.ss.getStateSpace()
    valid = 0
    queries = sample_queries(world, R, 12, seed=4)
    for q in queries:
        scene.ss.clear()
        scene.ss.setStartAndGoalStates(to_state(space, q[:2]), to_state(space, q[2:]))
        status = scene.ss.solve(5.0)
        if status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION:
            verdict = scene.validator(path_to_array(scene.ss.getSolutionPath(), 2), q[:2], q[2:])
            assert verdict.valid, verdict.reason  # EXACT is only ever reported for valid paths
            valid += 1
    assert valid >= 9, valid  # the open room: the guarded descent and its chains solve nearly all


def test_a_field_of_another_method_is_refused(trained_room, trained_baselines, tmp_path):
    world, fbnt_model = trained_room
    scene = Scene.build(world, R, model=[fbnt_model, trained_baselines["ntfields"]])
    assert set(scene.models) == {"fbnt", "ntfields"} and scene.model is fbnt_model
    with pytest.raises(InputError, match="the pntfields planner needs a field trained with"):
        PlannerSpec("pntfields").build(scene)
    with pytest.raises(ValueError, match="the fbnt planner needs a fbnt field, not a ntfields one"):
        make_planner("fbnt", scene, model=trained_baselines["ntfields"])
    path = tmp_path / "ntf.pt"
    save_field(path, trained_baselines["ntfields"], world)
    with pytest.raises(InputError, match="ntf.pt: a ntfields field; the pntfields planner needs one trained with"):
        make_planner("pntfields", scene, model=str(path))
    with pytest.raises(InputError, match="a second ntfields field"):
        Scene.build(world, R, model=[path, trained_baselines["ntfields"]])


def test_the_learned_heuristic_needs_the_fbnt_field(trained_room, trained_baselines):
    scene = Scene.build(trained_room[0], R, model=trained_baselines["pntfields"])
    with pytest.raises(InputError, match="the fbnt planner needs a field trained with"):
        PlannerSpec("aitstar", "fbnt").build(scene)


def test_benchmark_runs_all_three_field_planners(trained_room, trained_baselines, tmp_path):
    from fbnt_ompl.bench.suite import parse_specs, run_suite

    world, fbnt_model = trained_room
    paths = []
    for name, model in (("fbnt", fbnt_model), *trained_baselines.items()):
        paths.append(tmp_path / f"{name}.pt")
        save_field(paths[-1], model, world)
    queries = sample_queries(world, R, 4, seed=6)
    res = run_suite(world, R, parse_specs("fbnt,ntfields,pntfields"), queries, 5.0, str(tmp_path / "bench"),
                    model_path=[str(p) for p in paths], progress=False)
    planners = res["summary"]["planners"]
    assert set(planners) == {"fbnt", "ntfields", "pntfields"}
    for key, s in planners.items():
        assert s["n_runs"] == 4 and s["n_crash"] == 0 and s["n_invalid"] == 0, key
        assert s["n_success"] >= 3, key  # the open room
    assert res["summary"]["extra"]["NTFields parameters"] == trained_baselines["ntfields"].n_params()
    assert res["summary"]["extra"]["PNTFields parameters"] == trained_baselines["pntfields"].n_params()
