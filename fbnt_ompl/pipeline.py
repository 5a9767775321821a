"""Train, then evaluate: the one pipeline behind ``fbnt-ompl train``, the sweeps' trainings and the benchmark scripts.

A checkpoint it writes holds the weights, the config, the subgoal graph the planner reads, and (with
``report_queries``) the field's report (success by range, failure kinds, T against FMM).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

from fbnt_ompl.field.config import FieldConfig

log = logging.getLogger(__name__)


def train_and_save(world, cfg: FieldConfig, output, report_queries: int = 100, device: str = "cpu",
                   progress: bool = True, as_json: bool = False) -> str:
    """What ``fbnt-ompl train`` does once its arguments are read: train ``cfg`` on ``world``, save the field with
    its subgoal graph and (``report_queries`` > 0) its report to ``output``; returns the report's text (JSON
    with ``as_json``; "" without a report). Ctrl-C saves the best state so far (never over a finished field) and
    raises KeyboardInterrupt."""
    from fbnt_ompl.field.checkpoint import save_field
    from fbnt_ompl.descent.descent import DEFAULT_GUARD
    from fbnt_ompl.evaluate.report import format_report, full_report
    from fbnt_ompl.descent.subgoals import field_graph, graph_to_dict
    from fbnt_ompl.train.trainer import train

    out = Path(output)
    log.info("training a field for '%s' (robot radius %.3f m) on %s", world.name, cfg.robot_radius, device)
    model, result = train(world, cfg, device=device, progress=progress)
    model = model.cpu()
    extra = {"train_s": result.seconds, "epochs": result.epochs, "best_loss": result.best_loss}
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
    save_field(out, model, world, extra=extra)  # saved before the report: no training is lost
    log.info("saved %s", out)
    graph = field_graph(model, world)  # stored with the field: the planner reads it instead of building it
    extra["subgoals"] = graph_to_dict(graph, DEFAULT_GUARD)
    save_field(out, model, world, extra=extra)
    if not report_queries:
        return ""
    rep = full_report(model, world, result, n_queries=report_queries, graph=graph)
    save_field(out, model, world, extra={**extra, "report": rep})
    return json.dumps(rep, indent=1, default=float) if as_json else format_report(rep)
