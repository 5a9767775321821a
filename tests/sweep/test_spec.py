"""Sweep specs: what a valid spec turns into (tasks, keys, shards) and one-line errors for bad ones."""

from __future__ import annotations

import pytest
import yaml

from fbnt_ompl.cli.commands import main
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.sweep.spec import load_spec
from fbnt_ompl.sweep.tasks import plan


def test_a_spec_becomes_keyed_train_tasks_and_shards(sweep_dir, tiny_spec):
    spec = load_spec(tiny_spec(sweep_dir))
    train, bench, maps = plan(spec)
    assert [t.label for t in train] == ["train tinya tiny seed 0", "train tinya tiny seed 1",
                                        "train tinyb tiny seed 0", "train tinyb tiny seed 1"]
    assert len({t.key for t in train}) == 4
    assert train[0].outputs[0] == sweep_dir / "out" / "train" / "tiny" / "seed0" / "tinya.pt"
    # per map: three shards of two queries for the planners without state, one shard of all six for LazyPRM
    assert [t.label.split(" ", 2)[2] for t in bench if t.group == "tinya"] == [
        "q000-001 fbnt,rrtconnect,fmm", "q002-003 fbnt,rrtconnect,fmm", "q004-005 fbnt,rrtconnect,fmm",
        "q000-005 lazyprm"]
    assert [t.models for t in bench if t.group == "tinya"] == [[("task", train[0].key)]] * 3 + [[]]  # LazyPRM: no field
    assert [m.name for m in maps] == ["tinya", "tinyb"] and maps[0].planners == ["fbnt", "rrtconnect", "lazyprm", "fmm"]
    assert maps[0].output == sweep_dir / "out" / "bench" / "tinya"


def test_keys_follow_what_determines_the_result(sweep_dir, tiny_spec):
    train, bench, _ = plan(load_spec(tiny_spec(sweep_dir)))
    again, bench_again, _ = plan(load_spec(tiny_spec(sweep_dir)))
    assert [t.key for t in train + bench] == [t.key for t in again + bench_again]
    longer, bench_longer, _ = plan(load_spec(tiny_spec(sweep_dir, epochs=4)))
    assert not {t.key for t in train} & {t.key for t in longer}
    field_shards = {t.key for t in bench if t.models}
    assert not field_shards & {t.key for t in bench_longer}  # a new field: new work for the shards that use it
    assert {t.key for t in bench if not t.models} <= {t.key for t in bench_longer}  # LazyPRM's does not change
    other_limit = plan(load_spec(tiny_spec(sweep_dir, time_limit=3.0)))[1]
    assert not {t.key for t in bench} & {t.key for t in other_limit}


def test_maps_selects_the_tasks_of_some_maps(sweep_dir, tiny_spec):
    train, bench, maps = plan(load_spec(tiny_spec(sweep_dir)), only={"tinyb"})
    assert {t.label.split()[1] for t in train + bench} == {"tinyb"} and [m.name for m in maps] == ["tinyb"]


def _spec(folder, data) -> str:
    p = folder / "bad.yaml"
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return str(p)


BAD = [
    ("train: [\n", "malformed YAML"),
    ({"name": "x"}, "nothing to do"),
    ({"train": {"maps": ["small_house"]}, "colour": 1}, "unknown key 'colour'"),
    ({"train": {"maps": ["small_house"], "epochs": 3}}, "train: unknown key 'epochs'"),
    ({"train": {"maps": []}}, "train.maps: expected at least one map"),
    ({"train": {"maps": ["small_house"], "seeds": ["a"]}}, "train.seeds[0]: expected an integer"),
    ({"train": {"maps": ["small_house"], "configs": {"x": {"method": "rrt"}}}}, "train.configs.x.method"),
    ({"bench": {"maps": ["small_house"], "planners": "rrtconnect,warp"}}, "bench.planners"),
    ({"bench": {"maps": ["small_house"], "planners": "fbnt"}}, "bench.models"),
    ({"bench": {"maps": ["small_house"], "planners": "fmm", "queries": 0}}, "bench.queries: expected at least 1"),
    ({"bench": {"maps": ["small_house"], "planners": "fmm", "time_limit": -1}}, "bench.time_limit"),
    ({"bench": {"maps": ["small_house"], "planners": "fbnt", "models": ["nowhere.pt"]}}, "'nowhere.pt': neither"),
]


@pytest.mark.parametrize("data, message", BAD, ids=[m for _, m in BAD])
def test_bad_specs_get_one_line_naming_the_file_and_key(tmp_path, capsys, data, message):
    path = _spec(tmp_path, data)
    with pytest.raises(InputError, match="bad.yaml") as exc:
        load_spec(path)
    assert message in str(exc.value)
    assert main(["sweep", path, "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err and "Traceback" not in err


def test_a_missing_spec_and_an_unknown_map_are_one_line_errors(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "none.yaml")]) == 2
    assert "none.yaml: sweep spec not found" in capsys.readouterr().err
    path = _spec(tmp_path, {"train": {"maps": ["no_such_map"]}})
    assert main(["sweep", path, "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "no_such_map" in err and len(err.strip().splitlines()) == 1


def test_a_data_parallel_config_is_its_own_work_and_takes_its_workers_cpus(sweep_dir, tiny_spec):
    spec = tiny_spec(sweep_dir, seeds=(0,), bench=False)
    data = yaml.safe_load(spec.read_text())
    plain, _, _ = plan(load_spec(spec))
    data["train"]["configs"]["tiny"]["workers"] = 1
    spec.write_text(yaml.safe_dump(data))
    one, _, _ = plan(load_spec(spec))
    data["train"]["configs"]["tiny"]["workers"] = 2
    spec.write_text(yaml.safe_dump(data))
    two, _, _ = plan(load_spec(spec))
    assert [t.key for t in one] == [t.key for t in plain] and [t.cpus for t in one] == [1, 1]
    assert not {t.key for t in two} & {t.key for t in plain}  # two workers draw other pairs: new work
    assert [t.cpus for t in two] == [2, 2] and [t.payload["workers"] for t in two] == [2, 2]
    assert two[0].label == "train tinya tiny seed 0 on 2 workers"
    data["train"]["configs"]["tiny"]["workers"] = 0
    spec.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError, match="workers 0: expected 1 to 4096"):
        plan(load_spec(spec))
