"""A sweep's tasks: what each one needs, the key that identifies its work, and the functions that do it.

A task's key is a SHA-256 over what determines its result (map fingerprint, resolved training config and seed;
for a benchmark shard its planners, queries, seed, limits and the keys of its models), so a rerun of the same
spec skips finished work and a changed setting makes new work. The work functions (:func:`train_work`,
:func:`bench_work`) take plain data, return plain data and write nothing outside a temporary folder: they run
the same in this process, in a local Ray worker or on a cluster node without a shared file system.
"""

from __future__ import annotations

import hashlib
import json
import logging
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.io import file_digest
from fbnt_ompl.sweep.spec import SweepSpec

log = logging.getLogger(__name__)


@dataclass
class Task:
    """One unit of work of a sweep."""

    key: str
    """SHA-256 of what determines the result (see the module docstring)."""
    kind: str
    """``train`` or ``bench``."""
    label: str
    """What it is, for people: ``train small_house default seed 0``, ``bench depot q010-019 fbnt,fmm``."""
    payload: dict
    """The work function's arguments (plain data and the world)."""
    outputs: list[Path] = field(default_factory=list)
    """Train: the checkpoint and its report text."""
    models: list[tuple[str, str]] = field(default_factory=list)
    """Bench: the checkpoints it needs, each ``("task", train key)`` or ``("file", path)``."""
    group: str = ""
    """Bench: the map whose result folder the shard is merged into."""
    cpus: int = 1
    """CPUs the task occupies: a data-parallel training's workers, else 1."""


@dataclass
class MapBench:
    """The benchmark of one map: its shards and where their merged result goes."""

    name: str
    world: Any
    queries: np.ndarray
    """``[n, 2d]`` seeded queries."""
    planners: list[str]
    """Planner keys in the spec's order."""
    shards: list[str]
    """Keys of the shard tasks."""
    output: Path
    time_limit: float
    seed: int
    robot_radius: float


def digest(data: Any) -> str:
    """SHA-256 of a JSON-able value (sorted keys)."""
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=_plain).encode()).hexdigest()


def _plain(x):
    if isinstance(x, np.ndarray):
        return hashlib.sha256(np.ascontiguousarray(x).tobytes()).hexdigest()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"{type(x).__name__} is not JSON-able")


def _load(spec: SweepSpec, name: str, cache: dict):
    from fbnt_ompl.core.maps import load_map

    if name not in cache:
        cache[name] = load_map(spec.source(name))
    return cache[name]


def train_config(spec: SweepSpec, config_name: str, map_name: str, world, seed: int):
    """The resolved FieldConfig of a training task (what ``fbnt-ompl train`` makes of the same flags)."""
    import dataclasses

    c = spec.train.configs[config_name]
    if c.config:
        c = dataclasses.replace(c, config=str(spec.resolve(c.config, map=map_name, config=config_name, seed=seed)))
    try:
        return c.resolve(world.dim, robot_radius=spec.train.robot_radius, seed=seed)
    except InputError as exc:
        raise InputError(f"{spec.path}: train.configs.{config_name} on {map_name}: {exc}") from None


def plan(spec: SweepSpec, only: Optional[set[str]] = None) -> tuple[list[Task], list[Task], list[MapBench]]:
    """The train tasks, the bench shard tasks and the per-map merges of ``spec`` (maps are loaded here; ``{map}``
    and the labels use the world's name); ``only``: the tasks of these maps (spec entries or world names)."""
    from fbnt_ompl.bench.suite import parse_specs
    from fbnt_ompl.core.queries import sample_queries

    worlds: dict = {}
    train_tasks: list[Task] = []
    trained: dict[tuple[str, str, int], Task] = {}
    by_key: dict[str, Task] = {}
    if spec.train is not None:
        t = spec.train
        for entry in _selected(t.maps, only):
            world = _load(spec, entry, worlds)
            map_name = world.name
            for config_name in t.configs:
                for seed in t.seeds:
                    cfg = train_config(spec, config_name, map_name, world, seed)
                    if (map_name, config_name, seed) in trained:
                        raise InputError(f"{spec.path}: train.maps: two maps named {map_name!r}")
                    workers = t.configs[config_name].workers or 1  # several workers draw other pairs: another key
                    key = digest({"kind": "train", "map": world.fingerprint(), "config": cfg.to_dict(),
                                  "report_queries": t.report_queries, **({"workers": workers} if workers > 1 else {})})
                    out = spec.resolve(t.output, map=map_name, config=config_name, seed=seed)
                    task = Task(key=key, kind="train", label=f"train {map_name} {config_name} seed {seed}"
                                + (f" on {workers} workers" if workers > 1 else ""),
                                payload={"world": world, "config": cfg.to_dict(), "report_queries": t.report_queries,
                                         "workers": workers},
                                outputs=[out, out.with_name(out.stem + ".train.txt")], cpus=workers)
                    train_tasks.append(task)
                    trained[(map_name, config_name, seed)] = by_key[key] = task
    bench_tasks: list[Task] = []
    maps: list[MapBench] = []
    if spec.bench is not None:
        b = spec.bench
        specs = parse_specs(b.planners, b.objective)
        model_seed = b.model_seed if b.model_seed is not None else (spec.train.seeds[0] if spec.train else 0)
        for entry in _selected(b.maps, only):
            world = _load(spec, entry, worlds)
            map_name = world.name
            if any(m.name == map_name for m in maps):
                raise InputError(f"{spec.path}: bench.maps: two maps named {map_name!r}")
            models: list[tuple[str, str]] = []
            for m in b.models:
                if spec.train is not None and m in spec.train.configs:
                    models.append(("task", trained[(map_name, m, model_seed)].key))
                else:
                    p = spec.resolve(m, map=map_name, config="", seed=model_seed)
                    if not p.is_file():
                        raise InputError(f"{spec.path}: bench.models: {p}: checkpoint not found")
                    models.append(("file", str(p)))
            model_keys = [k if kind == "task" else file_digest(Path(k)) for kind, k in models]
            model_names = [k if kind == "file" else str(by_key[k].outputs[0]) for kind, k in models]
            queries = sample_queries(world, b.robot_radius, b.queries, seed=b.seed)
            groups = [[s for s in specs if not s.keeps_roadmap]] + [[s] for s in specs if s.keeps_roadmap]
            shard_keys = []
            for group in groups:
                if not group:
                    continue
                size = len(queries) if group[0].keeps_roadmap else b.shard_size
                names = ",".join(s.key for s in group)
                needs = any(s.needs_model for s in group)  # a shard without field planners waits for no training
                for lo in range(0, len(queries), size):
                    ids = list(range(lo, min(lo + size, len(queries))))
                    payload = {"world": world, "robot_radius": b.robot_radius, "planners": names,
                               "objective": b.objective, "queries": queries[ids], "query_ids": ids, "seed": b.seed,
                               "time_limit": b.time_limit, "heuristic_scale": b.heuristic_scale,
                               "roadmap_warmup": b.roadmap_warmup}
                    key = digest({"kind": "bench", "map": world.fingerprint(), "models": model_keys if needs else [],
                                  **payload, "world": None})
                    payload["model_names"] = model_names if needs else []  # for messages only: not in the key
                    bench_tasks.append(Task(key=key, kind="bench", group=map_name, payload=payload,
                                            models=models if needs else [],
                                            label=f"bench {map_name} q{ids[0]:03d}-{ids[-1]:03d} {names}"))
                    shard_keys.append(key)
            maps.append(MapBench(name=map_name, world=world, queries=queries, planners=[s.key for s in specs],
                                 shards=shard_keys, output=spec.resolve(b.output, map=map_name, config="", seed=b.seed),
                                 time_limit=b.time_limit, seed=b.seed, robot_radius=b.robot_radius))
    return train_tasks, bench_tasks, maps


def _selected(entries: list[str], only: Optional[set[str]]) -> list[str]:
    if only is None:
        return list(entries)
    return [e for e in entries if e in only or Path(e).stem in only]


def _one_thread() -> None:
    """One torch thread per task (the tasks are the parallelism), OMPL quiet."""
    import torch

    torch.set_num_threads(1)
    from fbnt_ompl.ompl import set_log_level

    set_log_level("error")


def train_work(payload: dict) -> dict:
    """Train one field: ``{"model": checkpoint bytes, "report": report text, "train_s": seconds}``; with
    ``workers`` > 1 this task is worker 0 of a data-parallel training on the sweep's Ray
    (:mod:`fbnt_ompl.train.parallel`)."""
    from fbnt_ompl.field.checkpoint import read_checkpoint
    from fbnt_ompl.evaluate.report import format_report
    from fbnt_ompl.pipeline import train_and_save
    from fbnt_ompl.field.config import FieldConfig

    _one_thread()
    cfg = FieldConfig.from_dict(payload["config"])
    with tempfile.TemporaryDirectory(prefix="fbnt_sweep_") as tmp:
        out = Path(tmp) / "model.pt"
        trained = train_and_save(payload["world"], cfg, out, payload["report_queries"], progress=False,
                                 workers=payload.get("workers", 1))
        text = format_report(trained.report) if trained.report is not None else ""
        data = out.read_bytes()
        train_s = read_checkpoint(out).get("extra", {}).get("train_s")
    return {"model": data, "report": text, "train_s": train_s}


def bench_work(payload: dict, models: list[bytes]) -> dict:
    """Benchmark one shard: ``{"logs": {file name: OMPL log text}, "runs": [record dicts], "errors", "extra",
    "wall_time_s"}``."""
    from fbnt_ompl.bench.suite import parse_specs, run_suite_shard

    _one_thread()
    with tempfile.TemporaryDirectory(prefix="fbnt_sweep_") as tmp:
        paths = []
        for k, data in enumerate(models):
            p = Path(tmp) / f"model{k}.pt"
            p.write_bytes(data)
            paths.append(str(p))
        specs = parse_specs(payload["planners"], payload["objective"])
        try:
            ran = run_suite_shard(payload["world"], payload["robot_radius"], specs, payload["queries"],
                                  payload["query_ids"], payload["time_limit"], str(Path(tmp) / "out"),
                                  seed=payload["seed"], model_path=paths or None,
                                  heuristic_scale=payload["heuristic_scale"], roadmap_warmup=payload["roadmap_warmup"])
        except InputError as exc:  # name the checkpoints as the spec does, not by their copies here
            text = str(exc)
            for p, name in zip(paths, payload.get("model_names", [])):
                text = text.replace(p, name)
            raise InputError(text) from None
        logs = {p.name: p.read_text() for p in ran["logs"]}
    return {"logs": logs, "runs": [r.to_dict() for r in ran["runs"]], "errors": ran["errors"],
            "extra": ran["extra"], "wall_time_s": ran["wall_time_s"]}


def merge_map(bench: MapBench, shards: list[dict], plots: bool = True) -> dict:
    """Write one map's result folder from its shards' results, as a serial ``fbnt-ompl bench`` writes it:
    per-query logs (the planners of a query from every shard in one experiment), the Planner Arena databases,
    ``runs.json``, the summary and the plots. Returns :func:`fbnt_ompl.bench.runner.write_results`' result."""
    from fbnt_ompl.bench.omplog import merge_experiments, parse_log_text, write_log
    from fbnt_ompl.ompl.records import RunRecord
    from fbnt_ompl.bench.runner import write_results

    order = {name: k for k, name in enumerate(bench.planners)}
    by_query: dict[str, list] = {}
    for shard in shards:
        for name, text in shard["logs"].items():
            by_query.setdefault(name, []).append(parse_log_text(text, name))
    experiments = []
    (bench.output / "logs").mkdir(parents=True, exist_ok=True)
    for name in sorted(by_query):
        parts = sorted(by_query[name], key=lambda e: min(order.get(p.name.removeprefix("geometric_"), 99)
                                                         for p in e.planners) if e.planners else 99)
        exp = parts[0] if len(parts) == 1 else merge_experiments(parts[0].name, parts, parts[0].properties)
        exp.run_count = 1
        write_log(bench.output / "logs" / name, exp)
        experiments.append(exp)
    records = sorted((RunRecord.from_dict(r) for s in shards for r in s["runs"]),
                     key=lambda r: (r.query, order.get(r.planner, 99)))
    extra: dict = {}
    for s in shards:
        extra.update(s["extra"])
    return write_results(bench.world, bench.robot_radius, bench.planners, bench.queries, records, experiments,
                         bench.time_limit, bench.output, seed=bench.seed,
                         wall_time_s=sum(s["wall_time_s"] for s in shards), extra_info=extra,
                         errors=[e for s in shards for e in s["errors"]], plots=plots)
