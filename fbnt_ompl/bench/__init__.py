"""Benchmarking planners through ``ompl.tools.Benchmark``: logs, the Planner Arena database, summaries, plots.

:mod:`fbnt_ompl.bench.omplog` reads and writes OMPL benchmark logs and converts them to the SQLite
schema of OMPL's ``ompl_benchmark_statistics.py``; :mod:`fbnt_ompl.bench.runner` runs every query
with every planner on one shared ``SimpleSetup`` and writes the results. :mod:`fbnt_ompl.bench.settings` declares
a run's settings (the ``bench`` flags, a sweep's bench stage); :mod:`fbnt_ompl.bench.tables` holds what the
benchmark scripts (``benchmarks/*.py``) share: Markdown tables, results folders, failed jobs.
"""

from fbnt_ompl.bench.omplog import ExperimentLog, PlannerLog, format_log, logs_to_db, parse_log, write_log

__all__ = ["ExperimentLog", "PlannerLog", "format_log", "logs_to_db", "parse_log", "run_benchmark", "write_log"]


def __getattr__(name):  # lazy: the runner imports matplotlib and tqdm
    if name == "run_benchmark":
        from fbnt_ompl.bench.runner import run_benchmark

        return run_benchmark
    raise AttributeError(name)
