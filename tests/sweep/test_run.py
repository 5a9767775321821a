"""Sweeps on local Ray: the same checkpoints and benchmark rows as serial runs, resumable, a killed worker's task
retried, failures reported, Ctrl-C keeps what finished."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import yaml

from fbnt_ompl.cli.commands import main
from fbnt_ompl.sweep.run import run_sweep
from fbnt_ompl.sweep.spec import load_spec

pytest.importorskip("ray")

ROWS = """SELECT e.name, p.name, r.status, r.success, ROUND(r.path_len, 9) FROM runs r
          JOIN plannerConfigs p ON r.plannerid = p.id JOIN experiments e ON r.experimentid = e.id
          ORDER BY e.name, p.name"""


def rows(db: Path) -> list[tuple]:
    """(query, planner, status, success, path length) of every run of a Planner Arena database."""
    with sqlite3.connect(db) as c:
        return c.execute(ROWS).fetchall()


def weights(path: Path) -> dict:
    return torch.load(path, weights_only=True)["state_dict"]


def cli(*argv) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fbnt_ompl.cli", *map(str, argv)], capture_output=True, text=True,
                          timeout=900)


@pytest.fixture(scope="module")
def swept(tmp_path_factory, sweep_maps, tiny_spec):
    """A two-map, two-seed sweep of tiny trainings and a sharded benchmark, run on local Ray with two workers."""
    import shutil

    root = tmp_path_factory.mktemp("swept")
    shutil.copytree(sweep_maps, root / "maps")
    (root / "sweep").mkdir()
    spec = load_spec(tiny_spec(root / "sweep"))
    report = run_sweep(spec, jobs=2, progress=False)
    return spec, report


def test_the_sweep_runs_every_task(swept):
    spec, report = swept
    assert report.tasks == 4 + 2 * 4 and len(report.done) == report.tasks and not report.failed
    assert sorted(Path(p).name for p in report.merged) == ["tinya", "tinyb"]
    for seed in (0, 1):
        for m in ("tinya", "tinyb"):
            assert (spec.out / "train" / "tiny" / f"seed{seed}" / f"{m}.pt").exists()
            assert "success" in (spec.out / "train" / "tiny" / f"seed{seed}" / f"{m}.train.txt").read_text()


def test_sharded_benchmark_gives_the_rows_of_a_serial_one(swept):
    spec, _ = swept
    maps = spec.path.parent.parent / "maps"
    for m in ("tinya", "tinyb"):
        model = spec.out / "train" / "tiny" / "seed0" / f"{m}.pt"
        serial = spec.path.parent / f"serial_{m}"
        r = cli("bench", maps / f"{m}.yaml", "--planners", "fbnt,rrtconnect,lazyprm,fmm", "--model", model,
                "--queries", 6, "--robot-radius", 0.1, "--time-limit", 2, "--out", serial)
        assert r.returncode == 0, r.stderr[-2000:]
        merged = rows(spec.out / "bench" / m / "benchmark.db")
        assert len(merged) == 6 * 4 and merged == rows(serial / "benchmark.db")
        assert sum(row[3] for row in merged) > 0  # something solved: the comparison is of real paths
        assert len(rows(spec.out / "bench" / m / "benchmark_map.db")) == 24
        assert len(list((spec.out / "bench" / m / "logs").glob("query_*.log"))) == 6


def test_a_swept_checkpoint_equals_a_serial_training(swept):
    spec, _ = swept
    maps = spec.path.parent.parent / "maps"
    out = spec.path.parent / "serial.pt"
    r = cli("train", maps / "tinyb.yaml", "-o", out, "--config", spec.path.parent / "field.yaml", "--seed", 1,
            "--robot-radius", 0.1, "--report-queries", 4, "--no-progress")
    assert r.returncode == 0, r.stderr[-2000:]
    a, b = weights(out), weights(spec.out / "train" / "tiny" / "seed1" / "tinyb.pt")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_a_rerun_does_no_work(swept):
    spec, _ = swept
    model = spec.out / "train" / "tiny" / "seed0" / "tinya.pt"
    before = model.stat().st_mtime_ns, (spec.out / "bench" / "tinya" / "summary.json").stat().st_mtime_ns
    report = run_sweep(load_spec(spec.path), jobs=2, progress=False)
    assert report.skipped == report.tasks and not report.done and not report.merged and not report.failed
    assert (model.stat().st_mtime_ns, (spec.out / "bench" / "tinya" / "summary.json").stat().st_mtime_ns) == before


def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(d.name))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def _worker_running(driver: int, function: str) -> int | None:
    for pid in _descendants(driver):
        try:
            if Path(f"/proc/{pid}/cmdline").read_bytes().startswith(f"ray::{function}".encode()):
                return pid
        except OSError:
            pass
    return None


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # a test runner in a background shell ignores SIGINT


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_a_killed_task_is_retried(sweep_dir, tiny_spec):
    spec = tiny_spec(sweep_dir, epochs=12, seeds=(0,), bench=False)
    proc = subprocess.Popen([sys.executable, "-m", "fbnt_ompl.cli", "sweep", str(spec), "--jobs", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline, victim = time.time() + 120, None
        while victim is None and time.time() < deadline and proc.poll() is None:
            victim = _worker_running(proc.pid, "train_work")
            time.sleep(0.2)
        assert victim is not None, "no training task started"
        os.kill(victim, signal.SIGKILL)
        out, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-2000:]
    assert "retried after its worker died" in out and "2 attempts" in out, out + err
    assert "2 tasks: 2 run now, 0 finished before, 0 failed" in out
    assert (sweep_dir / "out" / "train" / "tiny" / "seed0" / "tinya.pt").exists()


def test_a_failing_task_is_reported_and_run_again_next_time(sweep_dir, tiny_spec, capsys):
    bad = sweep_dir / "broken.pt"
    bad.write_bytes(b"not a checkpoint")
    spec = tiny_spec(sweep_dir, seeds=(0,), bench=True)
    data = yaml.safe_load(spec.read_text())
    data.pop("train")
    data["bench"].update(models=[str(bad)], planners="fbnt,fmm", maps=[data["bench"]["maps"][0]])
    spec.write_text(yaml.safe_dump(data))
    assert main(["sweep", str(spec), "--jobs", "2"]) == 1
    out = capsys.readouterr().out
    assert "3 tasks: 0 run now, 0 finished before, 3 failed" in out
    assert out.count("FAILED bench tinya") == 3 and "broken.pt" in out and "Traceback" not in out
    assert main(["sweep", str(spec), "--dry-run"]) == 0
    assert capsys.readouterr().out.count("failed ") == 3
    assert main(["sweep", str(spec), "--jobs", "2"]) == 1  # failed tasks are not skipped: they run again
    assert "3 tasks: 0 run now, 0 finished before, 3 failed" in capsys.readouterr().out


NATIVE_TRACE = ("*** SIGABRT", "*** Aborted at", "*** SIGSEGV", "PC: @", "std::terminate", "core dumped")
"""What a native crash of Ray's core worker prints (absl's failure handler, glog, the C++ runtime)."""


def test_ctrl_c_after_the_first_task_keeps_it_and_stops_ray_in_order(sweep_dir, tiny_spec):
    """Ctrl-C (a real SIGINT to this process) at a point the test controls: right after the first task's result is
    stored. The sweep stops, exactly that task is kept, KeyboardInterrupt comes out, and a rerun does the rest."""
    spec = load_spec(tiny_spec(sweep_dir, epochs=3, seeds=(0, 1, 2), bench=False))

    def ctrl_c_after_first(line: str) -> None:
        if ": done in " in line:
            os.kill(os.getpid(), signal.SIGINT)

    old = signal.signal(signal.SIGINT, signal.default_int_handler)  # a runner in a background shell ignores it
    try:
        with pytest.raises(KeyboardInterrupt):
            run_sweep(spec, jobs=1, progress=False, echo=ctrl_c_after_first)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the sweep's handler is gone
    finally:
        signal.signal(signal.SIGINT, old)
    assert len(list((sweep_dir / "out" / ".sweep" / "tasks").glob("*.json"))) == 1
    assert not list((sweep_dir / "out").rglob("*.tmp"))
    report = run_sweep(spec, jobs=2, progress=False)
    assert (len(report.done), report.skipped, report.failed) == (5, 1, [])


@pytest.fixture
def ray_cluster(tmp_path):
    """A one-CPU Ray cluster of its own (``ray start --head --block``, token authentication as Ray requires);
    yields its address. Stopping the ``ray start`` process stops the cluster's processes and no others."""
    import secrets
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = dict(os.environ, RAY_AUTH_TOKEN=secrets.token_hex(32))
    head = subprocess.Popen([str(Path(sys.executable).with_name("ray")), "start", "--head", "--block",
                             f"--port={port}", "--num-cpus=1", "--include-dashboard=false",
                             "--disable-usage-stats"], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.time() + 60
        while time.time() < deadline:
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=1):
                    break
            except OSError:
                assert head.poll() is None, "ray start --head failed"
                time.sleep(0.5)
        yield f"127.0.0.1:{port}", env
    finally:
        head.terminate()
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)


def _interrupted_sweep(spec: Path, argv: list[str], env=None) -> tuple[int, str]:
    """``fbnt-ompl sweep`` in a process of its own, sent SIGINT once its first task has finished."""
    proc = subprocess.Popen([sys.executable, "-m", "fbnt_ompl.cli", "sweep", str(spec), *argv], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    try:
        line = ""
        while "done in" not in line:
            line = proc.stderr.readline()
            assert line or proc.poll() is None, "the sweep ended before a task finished"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, err


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("where", ["local", "cluster"])
def test_ctrl_c_exits_130_and_keeps_finished_tasks(sweep_dir, tiny_spec, request, where):
    spec = tiny_spec(sweep_dir, epochs=3, seeds=(0, 1, 2), bench=False)
    env, argv = None, ["--jobs", "1"]
    if where == "cluster":
        address, env = request.getfixturevalue("ray_cluster")
        argv = ["--address", address]
    code, err = _interrupted_sweep(spec, argv, env)
    assert code == 130, err[-2000:]
    assert "interrupted" in err and "Traceback" not in err, err[-2000:]
    assert not [m for m in NATIVE_TRACE if m in err], err[-2000:]
    finished = sorted((sweep_dir / "out" / ".sweep" / "tasks").glob("*.json"))
    assert 1 <= len(finished) < 6
    assert not list((sweep_dir / "out").rglob("*.tmp"))
    r = subprocess.run([sys.executable, "-m", "fbnt_ompl.cli", "sweep", str(spec), *argv], env=env,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    assert f"6 tasks: {6 - len(finished)} run now, {len(finished)} finished before, 0 failed" in r.stdout


def test_an_address_without_a_cluster_is_a_one_line_error(sweep_dir, tiny_spec, capsys):
    import socket

    with socket.socket() as sock:  # a port nothing listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    spec = tiny_spec(sweep_dir, seeds=(0,), bench=False)
    assert main(["sweep", str(spec), "--address", f"127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "no Ray cluster answers there" in err


def test_a_second_driver_on_the_same_records_is_refused(sweep_dir, tiny_spec, capsys):
    from fbnt_ompl.sweep.run import Store

    spec = tiny_spec(sweep_dir, seeds=(0,), bench=False)
    with Store(sweep_dir / "out").locked():
        assert main(["sweep", str(spec), "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert f"another sweep is running on these records (pid {os.getpid()})" in err
    assert not (sweep_dir / "out" / ".sweep" / "tasks").exists()  # nothing ran


def test_a_local_sweep_starts_its_own_ray_beside_a_started_cluster(sweep_dir, tiny_spec, monkeypatch):
    import ray._private.services as services

    # as if `ray start` had left a cluster's address in /tmp/ray/ray_current_cluster: a plain ray.init() would
    # join that cluster (and refuse num_cpus there)
    monkeypatch.setattr(services, "find_bootstrap_address", lambda temp_dir=None: "127.0.0.1:1")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    spec = load_spec(tiny_spec(sweep_dir, seeds=(0,), bench=False))
    lines: list[str] = []
    report = run_sweep(spec, jobs=1, progress=False, echo=lines.append)
    assert len(report.done) == report.tasks and not report.failed
    # the log without a terminal: each task's start, then its end
    label = report.done[0]
    assert lines.index(f"started {label}") < next(i for i, x in enumerate(lines) if f"{label}: done in " in x)



def test_run_jobs_runs_every_job_and_reports_a_failure_with_its_cause(tmp_path):
    from fbnt_ompl.sweep.run import run_jobs

    lines = []
    jobs = [str(tmp_path / "a"), str(tmp_path / "b"), str(tmp_path / "no" / "c"), str(tmp_path / "d")]
    out = run_jobs(os.mkdir, jobs, n_parallel=2, echo=lines.append)  # the third has no parent folder: it fails
    assert out[0] is None and out[1] is None and out[3] is None
    assert out[2] is not None and out[2].startswith("FileNotFoundError"), out[2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b", "d"]
    assert len(lines) == 4 and sum("failed" in line for line in lines) == 1


def test_a_data_parallel_training_runs_as_a_sweep_task(sweep_dir, tiny_spec):
    """``workers: 2``: the task is worker 0 and starts the second worker on the sweep's Ray; the two maps' trainings
    take both CPUs each, so they run one after the other."""
    spec = tiny_spec(sweep_dir, seeds=(0,), bench=False)
    data = yaml.safe_load(spec.read_text())
    data["train"]["configs"]["tiny"]["workers"] = 2
    spec.write_text(yaml.safe_dump(data))
    report = run_sweep(load_spec(spec), jobs=2, progress=False)
    assert not report.failed and len(report.done) == 2, report.lines()
    for name in ("tinya", "tinyb"):
        ckpt = torch.load(sweep_dir / "out" / "train" / "tiny" / "seed0" / f"{name}.pt", weights_only=True)
        assert ckpt["extra"]["workers"] == 2 and ckpt["extra"]["report"]["workers"] == 2
