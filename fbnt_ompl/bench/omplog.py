"""OMPL benchmark logs: parse, write, merge, and convert to the ``ompl_benchmark_statistics.py`` SQLite schema.

The ``ompl==1.7.0`` wheel ships ``ot.Benchmark`` but not the statistics script, so this module
reads the log format ``Benchmark::saveResultsToStream`` writes and builds the same database the
script builds (tables ``experiments``, ``plannerConfigs``, ``enums``, ``runs``, ``progress``, and
the views ``bestPlannerConfigsPerExperiment`` and ``bestPlannerConfigs``), so Planner Arena opens it.

Log layout (one experiment per file)::

    OMPL version 1.7.0
    Experiment <name>
    <k> experiment properties
    <name words> <TYPE> = <value>          (k lines)
    Running on <host>
    Starting at <date>
    <<<|  setup text  |>>>
    <<<|  cpu info    |>>>                 (optional)
    <seed> is the random seed
    <t> seconds per run
    <m> MB per run
    <n> runs per planner                   (optional)
    <s> seconds spent to collect the data
    <e> enum type                          (optional)
    <enum name>|<description 0>|...        (e lines)
    <p> planners
    then per planner: name, "<c> common properties", c lines "name = value",
    "<r> properties for each run", r lines "<name words> <TYPE>", "<n> runs",
    n lines "v1; v2; ...; ", optionally a progress block, and a line ".".

Database conventions copied from the script (so existing tools agree): a run property
``"solution length REAL"`` becomes column ``solution_length`` of type ``REAL``; an experiment
property ``"robot radius REAL"`` becomes column ``robotradius`` (words joined without a separator,
``-`` replaced by ``_``); empty, ``nan`` and ``inf`` values become NULL (this module also maps
``-inf`` to NULL); planner settings are the common-property lines, each with its newline,
followed by ``;``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import sqlite3
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Optional, Sequence

from fbnt_ompl.core.io import atomic_write, default_file_mode

log = logging.getLogger(__name__)

__all__ = [
    "ExperimentLog",
    "LogFormatError",
    "PlannerLog",
    "SCHEMA_COLUMNS",
    "format_log",
    "logs_to_db",
    "parse_log",
    "parse_log_text",
    "write_log",
]

SCHEMA_COLUMNS: dict[str, list[str]] = {
    "experiments": ["id", "name", "totaltime", "timelimit", "memorylimit", "runcount", "version", "hostname",
                    "cpuinfo", "date", "seed", "setup"],
    "plannerConfigs": ["id", "name", "settings"],
    "enums": ["name", "value", "description"],
    "runs": ["id", "experimentid", "plannerid"],
    "progress": ["runid", "time"],
}
"""The fixed columns of each table; ``experiments``, ``runs`` and ``progress`` gain property columns."""

_CREATE_TABLES = """
CREATE TABLE IF NOT EXISTS experiments
    (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512),
    totaltime REAL, timelimit REAL, memorylimit REAL, runcount INTEGER,
    version VARCHAR(128), hostname VARCHAR(1024), cpuinfo TEXT,
    date DATETIME, seed VARCHAR(24), setup TEXT);
CREATE TABLE IF NOT EXISTS plannerConfigs
    (id INTEGER PRIMARY KEY AUTOINCREMENT,
    name VARCHAR(512) NOT NULL, settings TEXT);
CREATE TABLE IF NOT EXISTS enums
    (name VARCHAR(512), value INTEGER, description TEXT,
    PRIMARY KEY (name, value));
CREATE TABLE IF NOT EXISTS runs
    (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER,
    FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
    FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS progress
    (runid INTEGER, time REAL, PRIMARY KEY (runid, time),
    FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
"""


class LogFormatError(ValueError):
    """An OMPL benchmark log that does not follow the expected layout."""


@dataclass
class PlannerLog:
    """One planner's block of a benchmark log."""

    name: str
    """Planner name as logged, e.g. ``geometric_RRTConnect``."""
    common: list[tuple[str, str]] = field(default_factory=list)
    """Common (parameter) properties ``(name, value)``, in log order."""
    properties: list[str] = field(default_factory=list)
    """Run property names with their type, e.g. ``"time REAL"``, in log order."""
    runs: list[list[str]] = field(default_factory=list)
    """Per run, the raw value strings in the order of :attr:`properties` (``""`` = missing)."""
    progress_properties: Optional[list[str]] = None
    """Progress property names with type (``"time REAL"`` first), or None when no progress block."""
    progress: Optional[list[list[list[str]]]] = None
    """Per run, per sample, raw values in the order of :attr:`progress_properties`."""

    def run_dicts(self) -> list[dict[str, str]]:
        """The runs as ``{"name TYPE": value}``, missing values left out."""
        return [{p: v for p, v in zip(self.properties, run) if v != ""} for run in self.runs]


@dataclass
class ExperimentLog:
    """One benchmark log file: an experiment with its planners."""

    name: str
    """Experiment name."""
    library: str = "OMPL"
    """Library name from the version line."""
    version: str = "0.0.0"
    """Library version from the version line (``0.0.0`` when absent, as the script does)."""
    properties: list[tuple[str, str]] = field(default_factory=list)
    """Experiment properties ``("name words TYPE", value)``."""
    hostname: str = "UNKNOWN"
    date: str = ""
    setup: str = ""
    """Setup text between ``<<<|`` and ``|>>>`` (ends with a newline when not empty)."""
    cpuinfo: Optional[str] = None
    seed: str = "0"
    time_limit: float = 0.0
    """Seconds per run."""
    memory_limit: float = 0.0
    """MB per run."""
    run_count: int = -1
    """Runs per planner (-1 when the log does not say)."""
    total_time: float = 0.0
    """Seconds spent to collect the data."""
    enums: list[tuple[str, list[str]]] = field(default_factory=list)
    """Enum types ``(name, [description of value 0, 1, ...])``."""
    planners: list[PlannerLog] = field(default_factory=list)


# --- parsing ---------------------------------------------------------------------------------------


class _Lines:
    """Line reader with one-line lookahead and error positions."""

    def __init__(self, text: str, source: str):
        self.lines = text.splitlines()
        self.i = 0
        self.source = source

    def peek(self) -> Optional[str]:
        return self.lines[self.i] if self.i < len(self.lines) else None

    def next(self, what: str) -> str:
        if self.i >= len(self.lines):
            raise LogFormatError(f"{self.source}: unexpected end of file, expected {what}")
        self.i += 1
        return self.lines[self.i - 1]

    def fail(self, what: str) -> LogFormatError:
        return LogFormatError(f"{self.source}:{self.i}: expected {what}, got {self.lines[self.i - 1]!r}")

    def count(self, suffix: str, what: str) -> int:
        """Read a line ``"<int> <suffix>"``."""
        line = self.next(what)
        tokens = line.split()
        if tokens[1:] != suffix.split():
            raise self.fail(what)
        try:
            return int(tokens[0])
        except (ValueError, IndexError):
            raise self.fail(what) from None

    def optional_value(self, suffix: str) -> Optional[str]:
        """First token of the next line if the line ends with ``suffix``, else None (nothing consumed)."""
        line = self.peek()
        if line is not None and line.split()[-len(suffix.split()):] == suffix.split() and len(line.split()) > 1:
            self.i += 1
            return line.split()[0]
        return None

    def block(self, required: bool, what: str) -> Optional[str]:
        """A ``<<<|`` ... ``|>>>`` block's text (each line with its newline)."""
        line = self.peek()
        if line is None or not line.startswith("<<<|"):
            if required:
                self.next(what)
                raise self.fail(what)
            return None
        self.i += 1
        body = []
        while True:
            line = self.next(f"'|>>>' closing the {what}")
            if line.startswith("|>>>"):
                return "".join(s + "\n" for s in body)
            body.append(line)


def parse_log(path: str | os.PathLike) -> ExperimentLog:
    """Parse one OMPL (geometric or control) benchmark log file.

    Raises :class:`LogFormatError` with the file and line when the layout is not as expected.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise LogFormatError(f"{path}: log file not found") from None
    return parse_log_text(text, str(path))


def parse_log_text(text: str, source: str = "<log>") -> ExperimentLog:
    """Parse the text of one benchmark log (see :func:`parse_log`)."""
    r = _Lines(text, source)
    exp = ExperimentLog(name="")
    first = r.peek()
    if first is not None and len(first.split()) >= 2 and first.split()[1] == "version":
        tokens = r.next("version line").split()
        exp.library, exp.version = tokens[0], tokens[-1]
    line = r.next("'Experiment <name>'")
    if not line.startswith("Experiment"):
        raise r.fail("'Experiment <name>'")
    exp.name = line[len("Experiment"):].strip()
    line = r.peek()
    if line is not None and line.split()[-2:] == ["experiment", "properties"]:
        n = r.count("experiment properties", "'<k> experiment properties'")
        for _ in range(n):
            key, sep, value = r.next("an experiment property").strip().partition(" = ")
            if not sep:
                raise r.fail("'<name> <TYPE> = <value>'")
            exp.properties.append((key, value))
    line = r.next("'Running on <host>'")
    if not line.startswith("Running on"):
        raise r.fail("'Running on <host>'")
    exp.hostname = line.split()[-1]
    line = r.next("'Starting at <date>'")
    if not line.startswith("Starting"):
        raise r.fail("'Starting at <date>'")
    exp.date = " ".join(line.split()[2:])
    exp.setup = r.block(True, "setup block '<<<|'") or ""
    exp.cpuinfo = r.block(False, "cpu info block")
    try:
        exp.seed = _suffixed(r, "is the random seed")
        exp.time_limit = float(_suffixed(r, "seconds per run"))
        exp.memory_limit = float(_suffixed(r, "MB per run"))
        runs = r.optional_value("runs per planner")
        exp.run_count = int(runs) if runs is not None else -1
        exp.total_time = float(_suffixed(r, "seconds spent to collect the data"))
    except ValueError as exc:
        if isinstance(exc, LogFormatError):
            raise
        raise r.fail("a number") from None
    line = r.peek()
    if line is not None and len(line.split()) >= 2 and line.split()[-2] == "enum":
        n_enums = int(r.next("enum count").split()[0])
        for _ in range(n_enums):
            parts = r.next("an enum line").split("|")
            exp.enums.append((parts[0], parts[1:]))
    n_planners = r.count("planners", "'<p> planners'")
    for _ in range(n_planners):
        exp.planners.append(_parse_planner(r))
    return exp


def _suffixed(r: _Lines, suffix: str) -> str:
    line = r.next(f"'<value> {suffix}'")
    if line.split()[1:] != suffix.split():
        raise r.fail(f"'<value> {suffix}'")
    return line.split()[0]


def _parse_planner(r: _Lines) -> PlannerLog:
    p = PlannerLog(name=r.next("a planner name"))
    for _ in range(r.count("common properties", "'<c> common properties'")):
        key, _sep, value = r.next("a common property").partition(" = ")
        p.common.append((key, value))
    for _ in range(r.count("properties for each run", "'<r> properties for each run'")):
        p.properties.append(r.next("a run property name").strip())
    for _ in range(r.count("runs", "'<n> runs'")):
        values = r.next("a run").split("; ")[:-1]
        values = [v.strip() for v in values]
        if len(values) != len(p.properties):
            raise r.fail(f"{len(p.properties)} values separated by '; '")
        p.runs.append(values)
    line = r.next("'.' or a progress block").strip()
    if line != ".":
        try:
            n_props = int(line.split()[0])
        except (ValueError, IndexError):
            raise r.fail("'<k> progress properties for each run' or '.'") from None
        p.progress_properties = [r.next("a progress property name").strip() for _ in range(n_props)]
        p.progress = []
        for _ in range(r.count("runs", "'<n> runs' of progress data")):
            samples = r.next("a progress data line").split(";")[:-1]
            p.progress.append([s.split(",")[:-1] for s in samples])
        if r.next("'.'").strip() != ".":
            raise r.fail("'.'")
    return p


def _union(lists: Iterable[Optional[list[str]]]) -> list[str]:
    """Names in first-seen order over several property lists."""
    out: list[str] = []
    for names in lists:
        out += [n for n in (names or []) if n not in out]
    return out


def merge_experiments(name: str, experiments: Sequence[ExperimentLog],
                      properties: Optional[list[tuple[str, str]]] = None) -> ExperimentLog:
    """One experiment ``name`` whose runs are all runs of ``experiments`` (e.g. one run per query of a map), so
    Planner Arena shows distributions over them; planners are matched by name, properties missing from a run
    stay empty. Header fields come from the first experiment; ``properties`` replace its experiment
    properties (the per-query ones, such as start and goal, do not describe the merged experiment)."""
    if not experiments:
        raise ValueError("no experiments to merge")
    first = experiments[0]
    out = ExperimentLog(name=name, library=first.library, version=first.version,
                        properties=list(properties if properties is not None else first.properties),
                        hostname=first.hostname, date=first.date, setup=first.setup, cpuinfo=first.cpuinfo,
                        seed=first.seed, time_limit=first.time_limit, memory_limit=first.memory_limit,
                        total_time=sum(e.total_time for e in experiments), enums=list(first.enums))
    names = _union([[p.name for p in e.planners] for e in experiments])
    for pname in names:
        blocks = [p for e in experiments for p in e.planners if p.name == pname]
        merged = PlannerLog(name=pname, common=list(blocks[0].common),
                            properties=_union(b.properties for b in blocks))
        for b in blocks:
            for run in b.runs:
                have = dict(zip(b.properties, run))
                merged.runs.append([have.get(prop, "") for prop in merged.properties])
        if all(b.progress_properties for b in blocks):
            merged.progress_properties = _union(b.progress_properties for b in blocks)
            merged.progress = []
            for b in blocks:
                for run in b.progress or [[] for _ in b.runs]:
                    merged.progress.append([[dict(zip(b.progress_properties, sample)).get(prop, "")
                                             for prop in merged.progress_properties] for sample in run])
        out.planners.append(merged)
    out.run_count = max((len(p.runs) for p in out.planners), default=0)
    return out


# --- writing ---------------------------------------------------------------------------------------


def format_log(exp: ExperimentLog) -> str:
    """The log text of ``exp`` in ``Benchmark::saveResultsToStream``'s layout (parses back equal)."""
    out = [f"{exp.library} version {exp.version}", f"Experiment {exp.name or 'NO_NAME'}",
           f"{len(exp.properties)} experiment properties"]
    out += [f"{k} = {v}" for k, v in exp.properties]
    out += [f"Running on {exp.hostname or 'UNKNOWN'}", f"Starting at {exp.date}", "<<<|" + "\n" + exp.setup + "|>>>"]
    if exp.cpuinfo is not None:
        out.append("<<<|" + "\n" + exp.cpuinfo + "|>>>")
    out += [f"{exp.seed} is the random seed", f"{_num(exp.time_limit)} seconds per run",
            f"{_num(exp.memory_limit)} MB per run"]
    if exp.run_count >= 0:
        out.append(f"{exp.run_count} runs per planner")
    out.append(f"{_num(exp.total_time)} seconds spent to collect the data")
    if exp.enums:
        out.append(f"{len(exp.enums)} enum type" + ("s" if len(exp.enums) > 1 else ""))
        out += ["|".join([name, *values]) for name, values in exp.enums]
    out.append(f"{len(exp.planners)} planners")
    for p in exp.planners:
        out.append(p.name)
        out.append(f"{len(p.common)} common properties")
        out += [f"{k} = {v}" for k, v in p.common]
        out.append(f"{len(p.properties)} properties for each run")
        out += p.properties
        out.append(f"{len(p.runs)} runs")
        out += ["".join(f"{v}; " for v in run) for run in p.runs]
        if p.progress_properties is not None:
            out.append(f"{len(p.progress_properties)} progress properties for each run")
            out += p.progress_properties
            progress = p.progress or []
            out.append(f"{len(progress)} runs")
            out += ["".join("".join(f"{v}," for v in sample) + ";" for sample in run) for run in progress]
        out.append(".")
    return "\n".join(out) + "\n"


def _num(x: float) -> str:
    """A number the way C++ streams print it when it is integral (``1`` not ``1.0``)."""
    return str(int(x)) if float(x).is_integer() else repr(float(x))


def write_log(path: str | os.PathLike, exp: ExperimentLog) -> None:
    """Write ``exp`` as a benchmark log, atomically."""
    with atomic_write(path, "w") as fh:
        fh.write(format_log(exp))


# --- database --------------------------------------------------------------------------------------


def _q(name: str) -> str:
    """A quoted SQL identifier."""
    return '"' + name.replace('"', '""') + '"'


def _value(x: str):
    """Log value -> SQL parameter: empty, nan, inf, -inf -> NULL; else the string (column affinity converts)."""
    return None if (not x or x.lower() in ("nan", "inf", "-inf", "-nan")) else x


def _split_property(prop: str) -> tuple[str, str]:
    """``"solution length REAL"`` -> ``("solution_length", "REAL")``."""
    tokens = prop.split()
    if len(tokens) < 2:
        raise LogFormatError(f"run property {prop!r} has no type")
    return "_".join(tokens[:-1]), tokens[-1]


def _columns(c: sqlite3.Cursor, table: str) -> set[str]:
    c.execute(f"PRAGMA table_info({table})")
    return {row[1] for row in c.fetchall()}


def _add_columns(c: sqlite3.Cursor, table: str, columns: Iterable[tuple[str, str]]) -> None:
    have = _columns(c, table)
    for name, typ in columns:
        if name not in have:
            c.execute(f"ALTER TABLE {table} ADD {_q(name)} {typ}")
            have.add(name)


def _insert_experiment(c: sqlite3.Cursor, exp: ExperimentLog) -> int:
    props = []
    for key, value in exp.properties:
        tokens = key.split(" ")
        props.append(("".join(tokens[:-1]).replace("-", "_"), tokens[-1], value))
    _add_columns(c, "experiments", sorted((n, t) for n, t, _ in props))
    for name, values in exp.enums:
        c.execute("SELECT 1 FROM enums WHERE name = ?", (name,))
        if c.fetchone() is None:
            c.executemany("INSERT INTO enums VALUES (?,?,?)", [(name, j, d) for j, d in enumerate(values)])
    cols = ["name", "totaltime", "timelimit", "memorylimit", "runcount", "version", "hostname", "cpuinfo", "date",
            "seed", "setup"] + [n for n, _, _ in props]
    vals = [exp.name, exp.total_time, exp.time_limit, exp.memory_limit, exp.run_count,
            f"{exp.library} {exp.version}", exp.hostname, exp.cpuinfo, exp.date, exp.seed, exp.setup]
    vals += [v for _, _, v in props]
    c.execute(f"INSERT INTO experiments ({','.join(_q(x) for x in cols)}) VALUES ({','.join('?' * len(vals))})", vals)
    return int(c.lastrowid)


def _insert_planner(c: sqlite3.Cursor, experiment_id: int, p: PlannerLog) -> None:
    settings = "".join(f"{k} = {v}\n;" for k, v in p.common)
    c.execute("SELECT id FROM plannerConfigs WHERE (name=? AND settings=?)", (p.name, settings))
    row = c.fetchone()
    if row is None:
        c.execute("INSERT INTO plannerConfigs VALUES (?,?,?)", (None, p.name, settings))
        planner_id = int(c.lastrowid)
    else:
        planner_id = int(row[0])
    props = [_split_property(x) for x in p.properties]
    _add_columns(c, "runs", props)
    cols = ["experimentid", "plannerid"] + [n for n, _ in props]
    sql = f"INSERT INTO runs ({','.join(_q(x) for x in cols)}) VALUES ({','.join('?' * len(cols))})"
    run_ids = []
    for run in p.runs:
        c.execute(sql, [experiment_id, planner_id] + [_value(v) for v in run])
        run_ids.append(int(c.lastrowid))
    if p.progress_properties is None:
        return
    pprops = [_split_property(x) for x in p.progress_properties]
    _add_columns(c, "progress", pprops)
    cols = ["runid"] + [n for n, _ in pprops]
    sql = f"INSERT INTO progress ({','.join(_q(x) for x in cols)}) VALUES ({','.join('?' * len(cols))})"
    for run_id, samples in zip(run_ids, p.progress or []):
        for sample in samples:
            try:
                c.execute(sql, [run_id] + [_value(v) for v in sample])
            except sqlite3.IntegrityError:
                log.debug("ignoring duplicate progress sample of run %d", run_id)


def _create_views(c: sqlite3.Cursor) -> None:
    """The script's two views of the best planner configurations (by mean solved, then mean total time)."""
    total = "time + simplification_time" if "simplification_time" in _columns(c, "runs") else "time"
    s0 = (f"SELECT plannerid, plannerConfigs.name AS plannerName, experimentid, solved, {total} AS total_time "
          "FROM plannerConfigs INNER JOIN experiments INNER JOIN runs "
          "ON plannerConfigs.id=runs.plannerid AND experiments.id=runs.experimentid")
    if "solved" not in _columns(c, "runs"):
        return  # no runs at all: nothing to rank
    per_exp = ("SELECT plannerid, experimentid, MIN(avg_solved) AS avg_solved, avg_total_time FROM "
               "(SELECT plannerid, plannerName, experimentid, AVG(solved) AS avg_solved, "
               f"AVG(total_time) AS avg_total_time FROM ({s0}) GROUP BY plannerid, experimentid) "
               "GROUP BY plannerName, experimentid ORDER BY avg_solved DESC, avg_total_time ASC")
    overall = ("SELECT plannerid, MIN(avg_solved) AS avg_solved, avg_total_time FROM "
               "(SELECT plannerid, plannerName, AVG(solved) AS avg_solved, AVG(total_time) AS avg_total_time "
               f"FROM ({s0}) GROUP BY plannerid) "
               "GROUP BY plannerName ORDER BY avg_solved DESC, avg_total_time ASC")
    c.execute("DROP VIEW IF EXISTS bestPlannerConfigsPerExperiment")
    c.execute(f"CREATE VIEW bestPlannerConfigsPerExperiment AS {per_exp}")
    c.execute("DROP VIEW IF EXISTS bestPlannerConfigs")
    c.execute(f"CREATE VIEW bestPlannerConfigs AS {overall}")


def logs_to_db(db_path: str | os.PathLike, log_paths: Sequence[str | os.PathLike] | Iterable[ExperimentLog],
               append: bool = False) -> Path:
    """Build (or with ``append``, extend) the SQLite benchmark database ``db_path`` from logs.

    ``log_paths`` are log files (or already parsed :class:`ExperimentLog` objects), one experiment
    each. The database is written to a temporary file beside ``db_path`` and moved over it only
    when every log was read, so a failed conversion leaves the old file untouched.
    Returns ``db_path``.
    """
    db_path = Path(db_path)
    db_path.parent.mkdir(parents=True, exist_ok=True)
    experiments = [x if isinstance(x, ExperimentLog) else parse_log(x) for x in log_paths]
    fd, tmp = tempfile.mkstemp(dir=db_path.parent, prefix=f".{db_path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        if append and db_path.exists():
            shutil.copyfile(db_path, tmp)
            os.chmod(tmp, default_file_mode())  # mkstemp's 0600 would stick to the database
        else:
            os.unlink(tmp)  # sqlite creates it
        conn = sqlite3.connect(tmp)
        try:
            c = conn.cursor()
            c.execute("PRAGMA FOREIGN_KEYS = ON")
            c.executescript(_CREATE_TABLES)
            for exp in experiments:
                exp_id = _insert_experiment(c, exp)
                for p in exp.planners:
                    _insert_planner(c, exp_id, p)
            _create_views(c)
            conn.commit()
        finally:
            conn.close()
        os.replace(tmp, db_path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    log.info("wrote %s (%d experiments)", db_path, len(experiments))
    return db_path
