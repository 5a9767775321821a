"""The settings of a benchmark run, declared once.

:class:`BenchSettings` names what a benchmark runs: ``fbnt-ompl bench`` and the commands that share its options make
their flags from its fields (:func:`fbnt_ompl.cli.commands.add_settings_arguments`), a sweep's bench stage
(:class:`fbnt_ompl.sweep.spec.BenchStage`) takes the same names as keys, :func:`fbnt_ompl.bench.suite.run_suite`
the same defaults, and the benchmark scripts (``benchmarks/*.py``) the same flags with defaults of their own.
This module imports neither OMPL nor torch (a sweep spec is read without them).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from fbnt_ompl.core.robot import ROBOT_RADIUS


def _default_planners() -> str:
    from fbnt_ompl.ompl.registry import DEFAULT_PLANNERS  # the registry's package loads OMPL: only when asked

    return DEFAULT_PLANNERS


@dataclass
class BenchSettings:
    """What a benchmark runs: planners, seeded queries, seed, time limit, robot, objective, learned heuristic.

    Each field is declared here once: a flag is ``--`` and the name with dashes, its help the metadata's ``help``
    with ``{default}`` standing for the default in force; a sweep's bench stage takes the names as keys."""

    planners: str = field(default_factory=_default_planners, metadata={
        "help": "comma-separated planners; bitstar/aitstar/eitstar/lazyprmstar/rrtstar take +fbnt (learned "
                "heuristic), +fbnt-estimate or +fbnt-seed (see plan --heuristic); "
                "fbnt+repair repairs invalid stretches with RRTConnect; NAME+refine refines a planner's "
                "paths (rrtconnect+refine, gridastar+refine), fbnt+raw leaves the field's path unrefined"})
    """Comma-separated planners as ``fbnt-ompl bench --planners`` takes them (:func:`fbnt_ompl.bench.suite.parse_specs`;
    default :data:`fbnt_ompl.ompl.registry.DEFAULT_PLANNERS`)."""
    queries: int = field(default=50, metadata={"help": "seeded queries per map (default {default})"})
    """Seeded queries per map."""
    seed: int = field(default=0, metadata={"help": "seed of the random queries and of OMPL (default {default:g})"})
    """Seed of the queries and of OMPL."""
    time_limit: float = field(default=10.0, metadata={"help": "seconds per query (default {default:g})"})
    """Seconds per run."""
    robot_radius: float = field(default=ROBOT_RADIUS, metadata={
        "help": "robot disc/sphere radius in metres (default {default:g})"})
    """Robot radius in metres."""
    objective: str = field(default="length", metadata={
        "help": "what bitstar/aitstar/eitstar/lazyprmstar/rrtstar minimise: path length (default) or travel time "
                "under the TSDF speed, slow near walls (the learned T is its cost-to-go)"})
    """What the optimising planners minimise: ``length`` or ``time`` (:data:`fbnt_ompl.ompl.registry.OBJECTIVES`)."""
    heuristic_scale: Any = field(default=1.0, metadata={
        "help": "factor on the learned heuristic (< 1 is closer to admissible), or 'auto' to calibrate it so it "
                "under-estimates the optimal cost on 95%% of held-out pairs"})
    """Factor on the learned heuristic, or ``auto``."""
    roadmap_warmup: int = field(default=5, metadata={
        "help": "warm-up queries that grow a LazyPRM/PRM roadmap before timing (default {default})"})
    """Warm-up queries that grow a roadmap planner's graph before the timed runs."""

    @classmethod
    def default(cls, name: str) -> Any:
        """The declared default of field ``name``."""
        f = next(f for f in dataclasses.fields(cls) if f.name == name)
        return f.default_factory() if f.default is dataclasses.MISSING else f.default

    @classmethod
    def help(cls, name: str, default: Any = dataclasses.MISSING) -> str:
        """The help of field ``name``'s flag, naming ``default`` (default: the declared one)."""
        f = next(f for f in dataclasses.fields(cls) if f.name == name)
        return f.metadata["help"].format(default=cls.default(name) if default is dataclasses.MISSING else default)
