"""The benchmark settings declared once (``bench.settings.BenchSettings``): the CLI's flags, a sweep's bench stage and
the suite take its names and defaults; the scripts' Markdown tables and the planner lists of the registry."""

from __future__ import annotations

import argparse
import dataclasses

import pytest

from fbnt_ompl.bench.settings import BenchSettings
from fbnt_ompl.bench.tables import in_order, md_head, md_row, md_table
from fbnt_ompl.cli.commands import add_settings_arguments, build_parser
from fbnt_ompl.ompl import registry

SETTINGS = [f.name for f in dataclasses.fields(BenchSettings)]


def test_the_bench_command_takes_its_flags_and_defaults_from_the_settings():
    args = build_parser().parse_args(["bench", "small_house"])
    for name in SETTINGS:
        if name != "roadmap_warmup":  # bench warms roadmaps up by the suite's default, without a flag
            assert getattr(args, name) == (str(BenchSettings.default(name)) if name == "queries"
                                           else BenchSettings.default(name)), name
    assert args.planners == registry.DEFAULT_PLANNERS == "fbnt,rrtconnect,lazyprm,fmm"


def test_a_sweeps_bench_stage_has_the_settings_as_keys_in_order():
    from fbnt_ompl.sweep.spec import BenchStage

    names = [f.name for f in dataclasses.fields(BenchStage)]
    assert names == ["maps", *SETTINGS, "shard_size", "models", "model_seed", "output"]
    stage = BenchStage(maps=["small_house"])
    assert all(getattr(stage, n) == BenchSettings.default(n) for n in SETTINGS)


def test_script_flags_take_their_own_defaults_and_the_packages_types():
    ap = argparse.ArgumentParser()
    add_settings_arguments(ap, "queries", "time_limit", "robot_radius", "seed", "objective", queries=20, time_limit=5.0)
    args = ap.parse_args([])
    assert (args.queries, args.time_limit, args.robot_radius, args.seed, args.objective) == (20, 5.0, 0.2, 0, "length")
    assert "(default 5)" in BenchSettings.help("time_limit", 5.0)
    assert ap.parse_args(["--queries", "7", "--robot-radius", "0.1"]).queries == 7
    for bad in (["--queries", "0"], ["--robot-radius", "-1"], ["--objective", "speed"], ["--seed", "x"]):
        with pytest.raises(SystemExit):
            ap.parse_args(bad)


def test_markdown_tables_have_one_form():
    assert md_row(["a", 1, ""]) == "| a | 1 |  |"
    assert md_head(["x", "y"]) == "| x | y |\n|---|---|"
    assert md_table(["x"], [["1"], ["2"]]) == "| x |\n|---|\n| 1 |\n| 2 |"
    assert in_order({"c", "a", "z", "b"}, ("b", "a", "q")) == ["b", "a", "c", "z"]


def test_the_registry_declares_the_planner_facts():
    from fbnt_ompl.bench.suite import parse_specs
    from fbnt_ompl.ompl.planners.sampling import ROADMAP_TYPES, SAMPLING

    assert set(registry.PLANNER_NAMES) == set(registry.FIELD_PLANNERS)
    assert ROADMAP_TYPES == tuple(SAMPLING[n] for n in registry.ROADMAP_PLANNERS)
    assert {s.key for s in parse_specs(",".join(registry.OPTIMISING + registry.BASELINE_PLANNERS)) if s.keeps_roadmap} \
        == {"lazyprm"}
    assert set(registry.UNSEEDABLE) <= set(registry.OPTIMISING) and set(registry.ESTIMATE_READERS) <= set(registry.OPTIMISING)
