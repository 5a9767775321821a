"""Train, then evaluate: the one pipeline behind ``fbnt-ompl train``, the sweeps' trainings and the benchmark scripts.

A checkpoint it writes holds the weights, the config, the subgoal graph the planner reads, and (with
``report_queries``) the field's report (success by range, failure kinds, T against FMM).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from fbnt_ompl.field.config import FieldConfig

log = logging.getLogger(__name__)


@dataclass
class Trained:
    """What :func:`train_and_save` made."""

    model: object
    """The trained field (on the CPU, eval mode not set)."""
    result: object
    """The trainer's :class:`~fbnt_ompl.train.trainer.TrainResult`."""
    path: Path
    """The checkpoint written."""
    report: Optional[dict] = None
    """The field's report (:func:`~fbnt_ompl.evaluate.report.full_report`), None without one."""
    report_s: float = 0.0
    """Seconds spent on the subgoal graph and the report."""


def train_and_save(world, cfg: FieldConfig, output, report_queries: int = 100, device: str = "cpu",
                   progress: bool = True, chains: bool = True, quality: bool = False, workers: int = 1,
                   address: Optional[str] = None, on_start=None) -> Trained:
    """Train ``cfg`` on ``world`` and save the field to ``output`` with its subgoal graph (``chains``) and, with
    ``report_queries`` > 0, its report (with the paths' quality against FMM's and T / optimum: ``quality``). Ctrl-C saves the best state so far (never over a finished field) and
    raises KeyboardInterrupt; a checkpoint is written before the graph and the report, so no training is lost.

    ``workers`` > 1 trains data-parallel on Ray (:func:`~fbnt_ompl.train.parallel.train_parallel`, with ``address``
    and ``on_start``); a worker that fails raises :class:`~fbnt_ompl.core.errors.WorkerFailed` before anything is
    written. The checkpoint is written here either way, and records the workers when there were several."""
    from fbnt_ompl.descent.options import DEFAULT_GUARD
    from fbnt_ompl.descent.subgoals import field_graph, graph_to_dict
    from fbnt_ompl.evaluate.report import full_report
    from fbnt_ompl.field.checkpoint import save_field
    from fbnt_ompl.train.trainer import train

    out = Path(output)
    log.info("training a field for '%s' (robot radius %.3f m) on %s", world.name, cfg.robot_radius, device)
    if workers > 1:
        from fbnt_ompl.train.parallel import train_parallel

        model, result = train_parallel(world, cfg, workers, address=address, progress=progress, on_start=on_start)
    else:
        model, result = train(world, cfg, device=device, progress=progress)
    model = model.cpu()
    extra = {"train_s": result.seconds, "cpu_s": result.cpu_s, "epochs": result.epochs, "best_loss": result.best_loss}
    if workers > 1:
        extra["workers"] = int(workers)
    if result.interrupted:
        # An interrupted training never replaces a finished one: with no epoch done there is nothing to keep,
        # else the best state so far goes to the output path only if nothing is there yet.
        if result.epochs == 0:
            log.warning("interrupted before the first epoch finished: nothing saved")
        else:
            target = out if not out.exists() else out.with_name(out.stem + ".interrupted" + out.suffix)
            save_field(target, model, world, extra={**extra, "interrupted": True})
            log.warning("interrupted after %d epochs: saved the best state to %s", result.epochs, target)
        raise KeyboardInterrupt
    save_field(out, model, world, extra=extra)
    log.info("saved %s", out)
    t0 = time.perf_counter()
    graph = None
    if chains:
        graph = field_graph(model, world)  # stored with the field: the planner reads it instead of building it
        extra["subgoals"] = graph_to_dict(graph, DEFAULT_GUARD)
        save_field(out, model, world, extra=extra)
    trained = Trained(model, result, out)
    if report_queries:
        trained.report = full_report(model, world, result, n_queries=report_queries, graph=graph, chains=chains,
                                     quality=quality)
        save_field(out, model, world, extra={**extra, "report": trained.report})
    trained.report_s = round(time.perf_counter() - t0, 1)
    return trained
