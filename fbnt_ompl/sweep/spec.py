"""A sweep's specification: what to train (maps x seeds x training configs) and what to benchmark (maps x
planners x query shards), read from YAML (``yaml.safe_load``) into typed dataclasses.

Paths in a spec are relative to the spec file's folder. Output paths are templates over ``{out}`` (the
sweep's folder), ``{map}``, ``{config}`` and ``{seed}``. Bad input is an :class:`~fbnt_ompl.core.errors.InputError`
naming the file, the key and what is expected.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from fbnt_ompl.bench.settings import BenchSettings
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.robot import ROBOT_RADIUS
from fbnt_ompl.train.options import TrainOptions


@dataclass
class _Stage:
    """What every stage has first: its maps."""

    maps: list[str]
    """Shipped map names or map files (relative to the spec file)."""


@dataclass
class TrainStage(_Stage):
    """Train every config on every map with every seed: one task each."""

    configs: dict[str, TrainOptions] = field(default_factory=lambda: {"default": TrainOptions()})
    """Training configs by name (default: one config ``default`` with ``fbnt-ompl train``'s defaults)."""
    seeds: list[int] = field(default_factory=lambda: [0])
    """Seeds of weights and training pairs."""
    robot_radius: float = ROBOT_RADIUS
    """Robot radius in metres."""
    report_queries: int = 100
    """Seeded queries of each field's report (0: no report)."""
    output: str = "{out}/train/{config}/seed{seed}/{map}.pt"
    """Checkpoint path template; the training's report is written beside it as ``<stem>.train.txt``."""


@dataclass
class BenchStage(BenchSettings, _Stage):
    """Benchmark the planners on each map's seeded queries through ``ompl.tools.Benchmark`` (as ``fbnt-ompl
    bench``), in shards of queries; the shards of a map are merged into one result folder.

    Its keys are ``maps``, the settings of :class:`~fbnt_ompl.bench.settings.BenchSettings` (``planners``,
    ``queries``, ``seed``, ``time_limit``, ``robot_radius``, ``objective``, ``heuristic_scale``,
    ``roadmap_warmup``: ``fbnt-ompl bench``'s flags and defaults), then the sweep's own below."""

    shard_size: int = 10
    """Queries per task. Planners that keep a roadmap across queries (LazyPRM, PRM) run all of a map's queries in
    one task, so their runs are those of a serial benchmark."""
    models: list[str] = field(default_factory=list)
    """Checkpoints for the field planners and the learned heuristic: each the name of a training config of this
    spec (its checkpoint of the map, seed ``model_seed``) or a path template with ``{map}``."""
    model_seed: Optional[int] = None
    """Training seed whose checkpoints the benchmark uses (default: the train stage's first seed)."""
    output: str = "{out}/bench/{map}"
    """Result folder template (the files of ``fbnt-ompl bench --out``)."""


@dataclass
class SweepSpec:
    """A sweep: a train stage, a bench stage, or both (the bench stage may use the train stage's checkpoints)."""

    path: Path
    """The spec file."""
    name: str
    """The sweep's name (default: the file's stem)."""
    out: Path
    """The sweep's folder: its task records (``.sweep/``) and the default outputs."""
    train: Optional[TrainStage] = None
    bench: Optional[BenchStage] = None

    def resolve(self, template: str, **keys) -> Path:
        """An output template as a path (relative ones against the spec's folder)."""
        try:
            text = template.format(out=self.out, **keys)
        except (KeyError, IndexError, ValueError) as exc:
            raise InputError(f"{self.path}: output template {template!r}: {exc!s} (use {{out}}, {{map}}, "
                             "{config}, {seed})") from None
        p = Path(text)
        return Path(os.path.normpath(p if p.is_absolute() else self.path.parent / p))

    def source(self, name: str) -> str:
        """A map of the spec: a shipped name as it is, a file resolved against the spec's folder."""
        from fbnt_ompl.core.maps import list_maps

        if name in {m["name"] for m in list_maps()}:
            return name
        p = Path(name)
        return os.path.normpath(p if p.is_absolute() else self.path.parent / p)


def _fail(path, where: str, what: str) -> InputError:
    return InputError(f"{path}: {where}: {what}")


def _build(cls, data: Any, path, where: str, **fixed):
    """A dataclass from a mapping, checking keys and the types of simple fields."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise _fail(path, where, f"expected a mapping of {', '.join(f.name for f in dataclasses.fields(cls))}")
    names = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(names) - set(fixed))
    if unknown:
        raise _fail(path, where, f"unknown key {unknown[0]!r} (expected one of {', '.join(n for n in names if n not in fixed)})")
    kwargs = dict(fixed)
    for key, value in data.items():
        kwargs[key] = _check(value, names[key].type, path, f"{where}.{key}")
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise _fail(path, where, str(exc).split(".__init__() ")[-1]) from None


def _check(value: Any, typ: str, path, where: str) -> Any:
    """``value`` checked against a field's annotation (as a string: ``Optional[int]``, ``list[str]`` ...)."""
    optional = typ.startswith("Optional[")
    base = typ[len("Optional["):-1] if optional else typ
    if value is None:
        if optional:
            return None
        raise _fail(path, where, f"expected {base}, got nothing")
    if base in ("int", "float"):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (base == "int" and not isinstance(value, int)):
            raise _fail(path, where, f"expected {'an integer' if base == 'int' else 'a number'}, got {value!r}")
        if value < 0:
            raise _fail(path, where, f"expected a non-negative number, got {value!r}")
        return float(value) if base == "float" else int(value)
    if base == "str":
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return str(value)
        if not isinstance(value, str):
            raise _fail(path, where, f"expected a string, got {value!r}")
        return value
    if base in ("list[str]", "list[int]"):
        items = value if isinstance(value, list) else [value]
        return [_check(v, base[5:-1], path, f"{where}[{k}]") for k, v in enumerate(items)]
    return value


def load_spec(path: str | os.PathLike, out: Optional[str | os.PathLike] = None) -> SweepSpec:
    """Read and check a sweep spec; ``out`` overrides its ``out`` (default ``<spec folder>/<name>_out``)."""
    from fbnt_ompl.core.io import read_yaml

    path = Path(path)
    data = read_yaml(path, "sweep spec", "a sweep spec (YAML)")
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping with 'train' and/or 'bench' (and optionally 'name', 'out')")
    unknown = sorted(set(data) - {"name", "out", "train", "bench"})
    if unknown:
        raise InputError(f"{path}: unknown key {unknown[0]!r} (expected name, out, train, bench)")
    if not data.get("train") and not data.get("bench"):
        raise InputError(f"{path}: nothing to do: give a 'train' and/or a 'bench' stage")
    name = str(data.get("name") or path.stem)
    out_text = out if out is not None else data.get("out") or f"{name}_out"
    out_path = Path(out_text)
    if out is None and not out_path.is_absolute():
        out_path = path.parent / out_path
    spec = SweepSpec(path=path, name=name, out=out_path)
    if data.get("train"):
        t = data["train"]
        configs = t.get("configs") if isinstance(t, dict) else None
        if configs is not None:
            if not isinstance(configs, dict) or not configs:
                raise _fail(path, "train.configs", "expected a mapping of config names to settings")
            t = {**t, "configs": {str(k): _build(TrainOptions, v, path, f"train.configs.{k}")
                                  for k, v in configs.items()}}
        spec.train = _build(TrainStage, t, path, "train")
    if data.get("bench"):
        spec.bench = _build(BenchStage, data["bench"], path, "bench")
    _validate(spec)
    return spec


def _validate(spec: SweepSpec) -> None:
    """Values a stage needs: maps, known methods and planners, positive counts, models that exist."""
    from fbnt_ompl.bench.suite import parse_specs
    from fbnt_ompl.field.config import METHODS
    from fbnt_ompl.ompl.registry import OBJECTIVES

    path = spec.path
    for stage_name in ("train", "bench"):
        stage = getattr(spec, stage_name)
        if stage is None:
            continue
        if not stage.maps:
            raise _fail(path, f"{stage_name}.maps", "expected at least one map")
        if not stage.robot_radius > 0:
            raise _fail(path, f"{stage_name}.robot_radius", f"expected a positive radius in metres, got {stage.robot_radius}")
    if spec.train is not None:
        t = spec.train
        if not t.seeds:
            raise _fail(path, "train.seeds", "expected at least one seed")
        for name, c in t.configs.items():
            if c.method is not None and c.method not in METHODS:
                raise _fail(path, f"train.configs.{name}.method", f"{c.method!r}: expected one of {', '.join(METHODS)}")
            if c.time_budget is not None and not c.time_budget > 0:
                raise _fail(path, f"train.configs.{name}.time_budget", "expected a positive number of CPU seconds")
    if spec.bench is not None:
        b = spec.bench
        try:
            specs = parse_specs(b.planners, b.objective)
        except InputError as exc:
            raise _fail(path, "bench.planners", str(exc)) from None
        if b.objective not in OBJECTIVES:
            raise _fail(path, "bench.objective", f"{b.objective!r}: expected {' or '.join(OBJECTIVES)}")
        if b.queries < 1 or b.shard_size < 1:
            raise _fail(path, "bench.queries" if b.queries < 1 else "bench.shard_size", "expected at least 1")
        if not b.time_limit > 0:
            raise _fail(path, "bench.time_limit", "expected a positive number of seconds")
        if not (b.heuristic_scale == "auto" or (isinstance(b.heuristic_scale, (int, float))
                                                 and not isinstance(b.heuristic_scale, bool) and b.heuristic_scale > 0)):
            raise _fail(path, "bench.heuristic_scale", f"{b.heuristic_scale!r}: expected a positive factor or 'auto'")
        if any(s.needs_model for s in specs) and not b.models:
            raise _fail(path, "bench.models", "the field planners and the +fbnt heuristic need models: name a "
                                              "training config of this spec or give a path template with {map}")
        configs = spec.train.configs if spec.train is not None else {}
        for m in b.models:
            if m in configs:
                missing = sorted(set(b.maps) - set(spec.train.maps))  # the same entries (names or files)
                if missing:
                    raise _fail(path, "bench.models", f"config {m!r} is not trained on map {missing[0]!r} "
                                                      "(add it to train.maps)")
            elif "{map}" not in m and not spec.resolve(m).exists():
                raise _fail(path, "bench.models", f"{m!r}: neither a training config of this spec "
                                                  f"({', '.join(configs) or 'none'}) nor a checkpoint")
        if b.model_seed is not None and (spec.train is None or b.model_seed not in spec.train.seeds):
            raise _fail(path, "bench.model_seed", f"{b.model_seed}: not a seed of the train stage")
