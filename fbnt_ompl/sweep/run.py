"""Run a sweep's tasks as Ray tasks: local Ray by default (one task per core), a cluster with an address.

The driver (this process) keeps the sweep's records in ``<out>/.sweep/`` and writes every output atomically as
results arrive. Tasks go to Ray in the spec's order, one per CPU at a time (a data-parallel training takes
its workers' CPUs; list the longest first). A rerun
skips finished tasks (by key, :mod:`fbnt_ompl.sweep.tasks`), a failed task is run again on the next run, and
Ctrl-C keeps everything finished. Workers write nothing of their own: checkpoints and benchmark shards come back
as data, so a cluster needs no shared file system. A task whose worker dies (killed, out of memory, node lost) is
resubmitted up to ``retries`` times; an exception in a task fails it (reported with its one-line cause; the
traceback is in its record).
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import logging
import os
import shutil
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.interrupt import ctrl_c_deferred
from fbnt_ompl.core.shipped import portable_path
from fbnt_ompl.core.io import atomic_write, check_output_dir, check_output_file, file_digest, write_json
from fbnt_ompl.train.cluster import error_cause, start_ray
from fbnt_ompl.sweep.spec import SweepSpec
from fbnt_ompl.sweep.tasks import MapBench, Task, bench_work, merge_map, plan, train_work

log = logging.getLogger(__name__)

DEFAULT_RETRIES = 2
"""Resubmissions of a task whose worker died."""


def _bench_entry(payload: dict, *models: bytes) -> dict:
    """Ray resolves top-level object references only: the models come as separate arguments."""
    return bench_work(payload, list(models))


class Store:
    """The sweep's records: ``tasks/<key>.json`` (state, attempts, seconds, error), ``shards/<key>.json`` (a bench
    shard's result), ``merged/<map>.json`` (the shards a map's result folder was merged from)."""

    def __init__(self, out: Path):
        self.root = Path(out) / ".sweep"

    @contextlib.contextmanager
    def locked(self):
        """Hold ``.sweep/lock`` while a driver runs: a second driver on the same records is refused (one-line
        error naming the holder's pid) instead of running the same tasks and racing on the merges."""
        self.root.mkdir(parents=True, exist_ok=True)
        path = self.root / "lock"
        with open(path, "a+") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                fh.seek(0)
                holder = fh.read().strip() or "?"
                raise InputError(f"{self.root.parent}: another sweep is running on these records (pid {holder}); "
                                 "wait for it to end or give this one another 'out'") from None
            fh.seek(0)
            fh.truncate()
            fh.write(f"{os.getpid()}\n")
            fh.flush()
            try:
                yield
            finally:
                fh.truncate(0)
                fcntl.flock(fh, fcntl.LOCK_UN)

    def record(self, key: str) -> Optional[dict]:
        p = self.root / "tasks" / f"{key}.json"
        try:
            return json.loads(p.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return None

    def done(self, task: Task) -> bool:
        """Finished before, and its outputs are still what it wrote."""
        if task.kind == "bench":
            return self.shard_done(task.key)
        rec = self.record(task.key)
        if not rec or rec.get("state") != "done":
            return False
        try:
            return file_digest(task.outputs[0]) == rec.get("model_sha256")
        except FileNotFoundError:
            return False

    def shard_done(self, key: str) -> bool:
        """A benchmark shard finished before and its result is here."""
        return (self.record(key) or {}).get("state") == "done" and (self.root / "shards" / f"{key}.json").exists()

    def write_record(self, task: Task, state: str, **facts) -> None:
        write_json(self.root / "tasks" / f"{task.key}.json",
                   {"key": task.key, "kind": task.kind, "label": task.label, "state": state,
                    "finished": time.strftime("%Y-%m-%d %H:%M:%S"), **facts})

    def shard(self, key: str) -> dict:
        return json.loads((self.root / "shards" / f"{key}.json").read_text())

    def merged(self, name: str) -> Optional[dict]:
        try:
            return json.loads((self.root / "merged" / f"{name}.json").read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return None


@dataclass
class SweepReport:
    """What a run of a sweep did."""

    tasks: int = 0
    """Tasks of the spec."""
    skipped: int = 0
    """Finished by an earlier run."""
    done: list[str] = field(default_factory=list)
    """Labels of the tasks this run finished."""
    failed: list[tuple[str, str]] = field(default_factory=list)
    """(label, one-line cause) of the tasks that failed."""
    retried: list[tuple[str, int]] = field(default_factory=list)
    """(label, attempts) of the tasks resubmitted after their worker died."""
    merged: list[str] = field(default_factory=list)
    """Result folders written."""
    wall_s: float = 0.0

    def lines(self) -> list[str]:
        out = [f"{self.tasks} tasks: {len(self.done)} run now, {self.skipped} finished before, "
               f"{len(self.failed)} failed ({self.wall_s:.1f} s)"]
        out += [f"  retried after its worker died: {label} ({n} attempts)" for label, n in self.retried]
        out += [f"  FAILED {label}: {cause}" for label, cause in self.failed]
        out += [f"  wrote {p}" for p in self.merged]
        if self.failed:
            out.append("  failed tasks run again on the next run of the same spec (tracebacks in .sweep/tasks/)")
        return out


def run_sweep(spec: SweepSpec, address: Optional[str] = None, jobs: Optional[int] = None,
              retries: int = DEFAULT_RETRIES, progress: bool = True, echo: Optional[Callable[[str], None]] = None,
              plots: bool = True, only: Optional[set[str]] = None) -> SweepReport:
    """Run the tasks of ``spec`` not finished before, then merge each map's benchmark shards.

    Args:
        spec: the sweep (:func:`fbnt_ompl.sweep.spec.load_spec`).
        address: a Ray cluster's address (default ``RAY_ADDRESS``, else a local Ray with ``jobs`` CPUs).
        jobs: tasks at a time on local Ray (default: the machine's cores).
        retries: resubmissions of a task whose worker died.
        progress: a progress bar over the tasks (done, running, failed, ETA).
        echo: called with a line per task started, finished or failed (e.g. for a log when there is no terminal).
        plots: write the benchmark plots.
        only: run the tasks of these maps only (spec entries or map names).
    """
    from tqdm import tqdm

    t0 = time.perf_counter()
    train, bench, maps = plan(spec, only)
    if not train and not bench:
        raise InputError(f"--maps {', '.join(sorted(only or []))}: no map of {spec.path} is called that")
    for t in train:
        check_output_file(t.outputs[0], "train.output")
    for m in maps:
        check_output_dir(m.output, "bench.output")
    check_output_dir(spec.out, "out")
    store = Store(spec.out)
    report = SweepReport(tasks=len(train) + len(bench))
    say = echo or (lambda line: None)
    with store.locked():
        todo = [t for t in train + bench if not store.done(t)]
        report.skipped = report.tasks - len(todo)
        if todo:
            _execute(spec, store, todo, train, address, jobs, retries, progress, say, report, tqdm)
        for m in maps:
            path = _merge(store, m, plots)
            if path is not None:
                report.merged.append(str(path))
                say(f"merged {len(m.shards)} shards of {m.name} into {path}")
    report.wall_s = time.perf_counter() - t0
    return report


def _execute(spec, store: Store, todo: list[Task], train: list[Task], address, jobs, retries, progress, say,
             report: SweepReport, tqdm) -> None:
    """Run ``todo`` on Ray, storing each result as it arrives. Ctrl-C is held back (:func:`ctrl_c_deferred`) and
    polled: the loop stops, the running tasks are cancelled and their ends awaited, Ray is shut down, and only then
    KeyboardInterrupt is raised. So Ray never sees the interrupt inside its own calls, and nothing races."""
    with ctrl_c_deferred() as interrupted:
        _run_tasks(spec, store, todo, train, address, jobs, retries, progress, say, report, tqdm, interrupted)


def _run_tasks(spec, store: Store, todo: list[Task], train: list[Task], address, jobs, retries, progress, say,
               report: SweepReport, tqdm, interrupted: Callable[[], bool]) -> None:
    ray = start_ray(address, jobs)
    from ray import exceptions as rex

    died = tuple(getattr(rex, n) for n in ("WorkerCrashedError", "NodeDiedError", "ObjectLostError",
                                           "OwnerDiedError", "LocalRayletDiedError") if hasattr(rex, n))
    train_remote = ray.remote(train_work).options(num_cpus=1, max_retries=0)
    bench_remote = ray.remote(_bench_entry).options(num_cpus=1, max_retries=0)
    by_key = {t.key: t for t in train}
    model_refs: dict[str, object] = {}
    pending: dict = {}
    waiting = [t for t in todo if t.kind == "bench"]
    attempts: Counter = Counter()
    failed_keys: set[str] = set()
    todo_keys = {t.key for t in todo}
    finished_keys = {t.key for t in train if t.key not in todo_keys}  # trainings done before this run
    started: dict[str, float] = {}

    def model_ref(kind: str, key: str):
        if key not in model_refs:
            path = Path(key) if kind == "file" else by_key[key].outputs[0]
            model_refs[key] = ray.put(path.read_bytes())
        return model_refs[key]

    def submit(task: Task) -> None:
        attempts[task.key] += 1
        started[task.key] = time.perf_counter()
        if task.kind == "train":
            ref = train_remote.remote(task.payload)
        else:
            ref = bench_remote.remote(task.payload, *[model_ref(kind, key) for kind, key in task.models])
        pending[ref] = task
        say(f"started {task.label}" + (f" (attempt {attempts[task.key]})" if attempts[task.key] > 1 else ""))

    def fail(task: Task, cause: str, detail: str = "") -> None:
        failed_keys.add(task.key)
        store.write_record(task, "failed", error=cause, traceback=detail, attempts=attempts[task.key])
        report.failed.append((task.label, cause))
        say(f"FAILED {task.label}: {cause}")

    cpus = max(int(ray.cluster_resources().get("CPU", 1)), 1)
    bar = tqdm(total=len(todo), desc=f"sweep {spec.name}", unit="task", disable=not progress, dynamic_ncols=True)
    queue = [t for t in todo if t.kind == "train"]  # submitted in the spec's order, one per CPU at a time
    try:
        while (pending or waiting or queue) and not interrupted():
            for t in list(waiting):  # a shard is ready when the trainings it needs are finished
                deps = [key for kind, key in t.models if kind == "task"]
                if any(k in failed_keys for k in deps):
                    waiting.remove(t)
                    fail(t, "a training it needs failed: " + ", ".join(by_key[k].label for k in deps if k in failed_keys))
                    bar.update(1)
                elif all(k in finished_keys for k in deps):
                    waiting.remove(t)
                    queue.append(t)
            # a data-parallel training occupies its workers' CPUs; one that needs more than the cluster has
            # still runs when nothing else does (and fails with its own message if the CPUs never come)
            while queue and (not pending or sum(t.cpus for t in pending.values()) + queue[0].cpus <= cpus):
                submit(queue.pop(0))
            bar.set_postfix_str(f"done {len(report.done)}, running {len(pending)}, "
                                f"queued {len(queue) + len(waiting)}, failed {len(report.failed)}")
            if not pending:
                continue
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
            for ref in ready:
                task = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except died as exc:
                    if attempts[task.key] <= retries:
                        log.warning("%s: worker died (%s), resubmitting", task.label, type(exc).__name__)
                        say(f"retrying {task.label}: its worker died ({type(exc).__name__})")
                        queue.insert(0, task)
                        continue
                    fail(task, f"its worker died {attempts[task.key]} times ({type(exc).__name__})")
                except rex.RayTaskError as exc:
                    fail(task, error_cause(exc), str(exc))
                else:
                    seconds = time.perf_counter() - started[task.key]
                    _store_result(store, task, result, seconds, attempts[task.key])
                    finished_keys.add(task.key)
                    report.done.append(task.label)
                    if attempts[task.key] > 1:
                        report.retried.append((task.label, attempts[task.key]))
                    say(f"[{len(report.done) + len(report.failed)}/{len(todo)}] {task.label}: done in {seconds:.1f} s")
                bar.update(1)
        if interrupted():
            _cancel(ray, list(pending))
            say(f"interrupted: {len(report.done)} finished tasks kept, {len(pending) + len(queue) + len(waiting)} "
                "not finished")
    finally:
        bar.close()
        ray.shutdown()


def _store_result(store: Store, task: Task, result: dict, seconds: float, attempts: int) -> None:
    """Write a finished task's outputs atomically, then its record (a record always has its outputs)."""
    if task.kind == "train":
        model, text = task.outputs
        with atomic_write(model, "wb") as fh:
            fh.write(result["model"])
        with atomic_write(text) as fh:
            fh.write(result["report"] + ("\n" if result["report"] else ""))
        store.write_record(task, "done", seconds=seconds, attempts=attempts, train_s=result.get("train_s"),
                           model_sha256=file_digest(model), outputs=[str(p) for p in task.outputs])
    else:
        write_json(store.root / "shards" / f"{task.key}.json", result)
        store.write_record(task, "done", seconds=seconds, attempts=attempts, errors=result["errors"])


def _merge(store: Store, m: MapBench, plots: bool) -> Optional[Path]:
    """Merge a map's shards into its result folder when all are finished and the folder is not already their
    merge; the folder is written beside and swapped in, so an interrupted merge leaves the old one."""
    if not all(store.shard_done(k) for k in m.shards):
        return None
    rec = store.merged(m.name)
    if rec and rec.get("shards") == m.shards and rec.get("output") == str(m.output) \
            and (m.output / "summary.json").exists():
        return None
    tmp = m.output.with_name(f".{m.output.name}.merging")
    if tmp.exists():
        shutil.rmtree(tmp)
    final = m.output
    merge_map(dataclasses.replace(m, output=tmp), [store.shard(k) for k in m.shards], plots=plots)
    _fix_paths(tmp, final)
    old = final.with_name(f".{final.name}.old")
    if final.exists():
        if old.exists():
            shutil.rmtree(old)
        final.rename(old)
    tmp.rename(final)
    if old.exists():
        shutil.rmtree(old)
    write_json(store.root / "merged" / f"{m.name}.json", {"shards": m.shards, "output": str(final)})
    return final


def _fix_paths(tmp: Path, final: Path) -> None:
    """The summary names its files under the folder they end up in (as :func:`portable_path` names both)."""
    p = tmp / "summary.json"
    data = json.loads(p.read_text())
    data["files"] = {k: v.replace(str(tmp), str(final)).replace(portable_path(tmp), portable_path(final))
                     for k, v in data.get("files", {}).items()}
    write_json(p, data)


def print_plan(spec: SweepSpec, out=None, only: Optional[set[str]] = None) -> int:
    """``--dry-run``: every task with its state (to ``out``, default stdout); returns how many would run."""
    out = out or sys.stdout
    train, bench, maps = plan(spec, only)
    store = Store(spec.out)
    n = 0
    for t in train + bench:
        rec = store.record(t.key) or {}
        state = "done" if store.done(t) else ("failed" if rec.get("state") == "failed" else "to do")
        n += state != "done"
        print(f"{state:<7} {t.label}  [{t.key[:10]}]", file=out)
    for m in maps:
        print(f"merge   {len(m.shards)} shards of {m.name} -> {m.output}", file=out)
    print(f"{len(train) + len(bench)} tasks, {n} to run", file=out)
    return n


def run_jobs(work: Callable[[Any], Any], jobs: list, n_parallel: int = 2, label: Callable[[Any], str] = str,
             echo: Optional[Callable[[str], None]] = None) -> dict[int, Optional[str]]:
    """Run ``work(job)`` for every job as tasks on a local Ray of this process (``n_parallel`` at a time, one torch
    thread each): the parallel runner of the benchmark scripts, which keep their own outputs (each ``work`` writes
    its files atomically). Returns ``{index: None (done) or the failure's one-line cause}``; ``echo`` gets a line
    per finished job (default: the progress bar's ``write``). Ctrl-C cancels what runs and re-raises."""
    from tqdm import tqdm

    if not jobs:
        return {}
    with ctrl_c_deferred() as interrupted:  # as in _execute: Ray is stopped in order, then Ctrl-C is raised
        ray = start_ray(None, n_parallel)
        try:
            return _run_job_refs(ray, work, jobs, label, echo, interrupted, tqdm)
        finally:
            ray.shutdown()


def _run_job_refs(ray, work, jobs, label, echo, interrupted, tqdm) -> dict[int, Optional[str]]:
    remote = ray.remote(_job_entry).options(num_cpus=1, max_retries=0)
    bar = tqdm(total=len(jobs), unit="job", desc="jobs", dynamic_ncols=True)
    say = echo or bar.write
    pending = {remote.remote(work, job): k for k, job in enumerate(jobs)}
    out: dict[int, Optional[str]] = {}
    t0 = time.perf_counter()
    try:
        while pending and not interrupted():
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
            for ref in ready:
                k = pending.pop(ref)
                try:
                    ray.get(ref)
                    out[k] = None
                except Exception as exc:  # noqa: BLE001 - a failed job is reported, the others go on
                    out[k] = error_cause(exc)
                say(f"{label(jobs[k])}: {'done' if out[k] is None else 'failed: ' + out[k]} "
                    f"({time.perf_counter() - t0:.0f} s)")
                bar.update(1)
        if interrupted():
            _cancel(ray, list(pending))
    finally:
        bar.close()
    return out


def _cancel(ray, refs: list, timeout_s: float = 30.0) -> None:
    """Cancel the running tasks ``refs`` (their workers are killed) and wait until Ray has settled each (up to
    ``timeout_s``), so that ``ray.shutdown()`` does not tear the driver's core worker down under pending work."""
    for ref in refs:
        try:
            ray.cancel(ref, force=True)
        except Exception as exc:  # noqa: BLE001 - a task that ended meanwhile; the others are still cancelled
            log.debug("cancel: %s", exc)
    if refs:
        try:
            ray.wait(refs, num_returns=len(refs), timeout=timeout_s)
        except Exception as exc:  # noqa: BLE001 - nothing left to save: the driver shuts Ray down next
            log.debug("waiting for cancelled tasks: %s", exc)


def _job_entry(work, job):
    """A job of :func:`run_jobs` in its worker: one torch thread, OMPL quiet."""
    from fbnt_ompl.sweep.tasks import _one_thread

    _one_thread()
    return work(job)
