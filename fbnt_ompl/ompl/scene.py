"""The scene a planner runs in, built once, and the specification of a planner to build for it.

A :class:`Scene` is one map and one robot: the world, the robot radius, the FCL collision model, the
validator that judges paths, the OMPL ``SimpleSetup`` over them, and the trained field when one is
used. ``fbnt-ompl plan`` (:class:`~fbnt_ompl.ompl.session.PlanSession`) and ``fbnt-ompl bench``
(:func:`~fbnt_ompl.bench.suite.run_suite`) both build one scene and then one planner per
:class:`PlannerSpec`; nothing is stored on OMPL objects.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from fbnt_ompl.ompl import ob, og
from fbnt_ompl.core.collision import CollisionModel
from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.queries import check_queries, check_query
from fbnt_ompl.core.validate import Validator
from fbnt_ompl.core.world import GridWorld
from fbnt_ompl.ompl.registry import HEURISTICS, RAW, REFINE, UNSEEDABLE

log = logging.getLogger(__name__)

@dataclass(eq=False)
class Scene:
    """One map and one robot, with everything planners and the validator share (build with :meth:`build`)."""

    world: GridWorld
    """The map."""
    robot_radius: float
    """Radius of the robot disc (2D) or sphere (3D) in metres."""
    collision: CollisionModel
    """The FCL obstacles and robot, shared by the validity checker, the validator and query sampling."""
    validator: Validator
    """Judges every path (over :attr:`collision`)."""
    ss: og.SimpleSetup
    """The OMPL setup: state space, :class:`~fbnt_ompl.ompl.setup.DiscValidityChecker`, motion validator."""
    models: dict = field(default_factory=dict)
    """The trained fields by representation (``fbnt``, ``ntfields``, ``pntfields``; see :meth:`field`)."""
    scales: dict = field(default_factory=dict)
    """Calibrated learned-heuristic scales by objective (see :meth:`heuristic_scale`)."""
    path_refiner: Optional[object] = None
    """The refiner of ``+refine`` (see :meth:`refiner`), once built."""
    costmaps: dict = field(default_factory=dict)
    """gridastar's costmaps by speed model (see :meth:`costmap`), once built."""

    @classmethod
    def build(cls, world: GridWorld, robot_radius: float, model=None, force: bool = False,
              collision: Optional[CollisionModel] = None) -> "Scene":
        """The scene of ``world`` and a robot of ``robot_radius`` metres; ``model`` (a trained field or a
        checkpoint path, or a list of them, at most one per representation) is loaded and checked against the map
        (``force`` loads one made for another map); ``collision``: an FCL model of the same world and radius
        already built (e.g. to sample the queries)."""
        from fbnt_ompl.ompl.setup import make_simple_setup

        if not robot_radius > 0:
            raise InputError(f"robot radius {robot_radius}: expected a positive number of metres")
        if collision is not None and (collision.world is not world or collision.robot_radius != float(robot_radius)):
            raise ValueError("the collision model belongs to another world or robot radius")
        collision = collision or CollisionModel(world, robot_radius)
        ss = make_simple_setup(world, robot_radius, collision)
        models = {}
        if model is not None:
            from fbnt_ompl.ompl.planners.fbnt import load_model

            for item in (model if isinstance(model, (list, tuple)) else [model]):
                m = load_model(item, world, robot_radius, force=force)
                if m.method in models:
                    raise InputError(f"{item}: a second {m.method} field; give at most one model per method")
                models[m.method] = m
        return cls(world, float(robot_radius), collision, Validator(world, robot_radius, collision=collision), ss,
                   models)

    @property
    def model(self):
        """The FB-NTFields field (the learned heuristic's), else the only field given, else None."""
        if "fbnt" in self.models:
            return self.models["fbnt"]
        return next(iter(self.models.values())) if len(self.models) == 1 else None

    def field(self, method: str):
        """The trained field of representation ``method``; InputError naming what to give when there is none."""
        if method not in self.models:
            given = ", ".join(sorted(self.models)) or "none"
            raise InputError(f"the {method} planner needs a field trained with 'fbnt-ompl train --method {method}' "
                             f"(--model MODEL.pt; fields given: {given})")
        return self.models[method]

    @property
    def si(self) -> ob.SpaceInformation:
        """The OMPL space information."""
        return self.ss.getSpaceInformation()

    def check_query(self, start, goal, index: Optional[int] = None) -> None:
        """Raise :class:`InputError` when the start or goal is outside the map or in collision."""
        check_query(self.world, self.collision, start, goal, index)

    def check_queries(self, queries: np.ndarray, source: str = "") -> None:
        """:meth:`check_query` for every row of ``queries [n, 2d]``."""
        check_queries(self.world, self.collision, np.asarray(queries, float), source)

    def refiner(self):
        """The :class:`~fbnt_ompl.descent.refine.PathRefiner` of ``+refine`` on this scene (built once): the fbnt
        planner's, under the package's default TSDF speed, keeping the descent guard's clearance margin."""
        if self.path_refiner is None:
            from fbnt_ompl.descent.refine import PathRefiner
            from fbnt_ompl.field.config import SpeedConfig

            self.path_refiner = PathRefiner.from_world(self.world, self.robot_radius, SpeedConfig())
            lo, hi = self.world.lo, self.world.hi
            try:  # its compiled code loaded here, not in a timed solve
                self.path_refiner.warm_up(lo + 0.4 * (hi - lo), lo + 0.6 * (hi - lo))
            except Exception as exc:  # noqa: BLE001 (a real fault shows again in solve)
                log.debug("refiner warm-up failed: %s", exc)
        return self.path_refiner

    def costmap(self, speed_model: str = "tsdf"):
        """gridastar's :class:`~fbnt_ompl.core.gridastar.CostMap` of this scene under ``speed_model`` (built once per
        map, shared by ``gridastar`` and ``gridastar+refine``)."""
        if speed_model not in self.costmaps:
            from fbnt_ompl.ompl.planners.gridastar import build_costmap

            self.costmaps[speed_model] = build_costmap(self.world, self.robot_radius, speed_model)
        return self.costmaps[speed_model]

    def heuristic_scale(self, scale, objective: str = "length", seed: int = 0) -> float:
        """``scale`` as a number: ``"auto"`` calibrates the learned T on held-out pairs of this scene (once per
        objective, :func:`~fbnt_ompl.ompl.objectives.calibrate_scale`); without a model it is 1."""
        if scale != "auto":
            return float(scale)
        if "fbnt" not in self.models:
            return 1.0
        if objective not in self.scales:
            from fbnt_ompl.ompl.objectives import calibrate_scale

            self.scales[objective] = calibrate_scale(self.models["fbnt"], self.world, self.robot_radius, seed=seed,
                                                     objective=objective, collision=self.collision)
            log.info("learned heuristic scale calibrated to %.3f (%s)", self.scales[objective], objective)
        return self.scales[objective]


@dataclass(frozen=True)
class PlannerSpec:
    """A planner to build for a scene: its name, heuristic, objective and options (see :meth:`build`)."""

    name: str
    """One of :data:`fbnt_ompl.ompl.registry.PLANNERS`."""
    heuristic: str = "euclidean"
    """How the optimising planners use the field (:data:`~fbnt_ompl.ompl.registry.HEURISTICS`: ``euclidean``,
    ``fbnt``, ``fbnt-estimate``, ``fbnt-seed``); ``repair`` for ``fbnt`` means the learned planner with RRTConnect
    repair of invalid stretches."""
    objective: str = "length"
    """What the optimising planners minimise: ``length`` or ``time`` (:data:`fbnt_ompl.ompl.registry.OBJECTIVES`)."""
    options: dict = field(default_factory=dict)
    """Keyword options of the planner's constructor; with ``fbnt-seed``, ``seed_spacing`` (metres between seed
    states) goes to the :class:`~fbnt_ompl.ompl.seeding.FieldSeeder` instead."""
    refine: Optional[bool] = None
    """Refine the exact solutions (:data:`~fbnt_ompl.ompl.registry.REFINE`): True refines, False leaves a field
    planner's path as its descent found it, None is the planner's default (the field planners refine, the others
    do not)."""

    @property
    def key(self) -> str:
        """The planner's name in benchmarks: ``name``, ``+heuristic`` when the heuristic is not Euclidean, then
        ``+refine`` or ``+raw`` when :attr:`refine` is set."""
        key = self.name if self.heuristic == "euclidean" else f"{self.name}+{self.heuristic}"
        return key if self.refine is None else f"{key}+{REFINE if self.refine else RAW}"

    @property
    def needs_model(self) -> bool:
        """Whether the planner needs a trained field (``fbnt``, ``ntfields``, ``pntfields``, or a learned heuristic)."""
        from fbnt_ompl.ompl.registry import FIELD_PLANNERS, LEARNED_HEURISTICS

        return self.name in FIELD_PLANNERS or self.heuristic in LEARNED_HEURISTICS

    @property
    def keeps_roadmap(self) -> bool:
        """Whether the planner keeps a roadmap across queries (LazyPRM, PRM): its runs depend on the queries
        before them, so a benchmark cannot split its queries across processes."""
        from fbnt_ompl.ompl.registry import OPTIMISING, ROADMAP_PLANNERS

        return self.name in ROADMAP_PLANNERS and self.name not in OPTIMISING

    def check(self) -> None:
        """Raise :class:`InputError` for a name, heuristic or objective this package does not have."""
        from fbnt_ompl.ompl.registry import LEARNED_HEURISTIC_PLANNERS, OBJECTIVES, PLANNERS

        if self.name not in PLANNERS:
            raise InputError(f"planner {self.name!r}: expected one of {', '.join(PLANNERS)}")
        if self.objective not in OBJECTIVES:
            raise InputError(f"objective {self.objective!r}: expected one of {', '.join(OBJECTIVES)}")
        from fbnt_ompl.ompl.registry import FIELD_PLANNERS

        if self.refine is False and self.name not in FIELD_PLANNERS:
            raise InputError(f"planner {self.name} does not refine its paths unless asked (+refine); +raw is for "
                             f"the field planners ({', '.join(FIELD_PLANNERS)}), which refine by default")
        if self.name in FIELD_PLANNERS and self.heuristic == "repair":
            return
        if self.heuristic not in HEURISTICS:
            raise InputError(f"heuristic {self.heuristic!r}: expected one of {', '.join(HEURISTICS)}")
        if self.heuristic == "fbnt-seed" and self.name in UNSEEDABLE:
            raise InputError(f"planner {self.name} with heuristic fbnt-seed overruns its time limit in OMPL 1.7.0 "
                             f"(its informed sampler rejects samples without limit); use bitstar, eitstar or rrtstar")
        if self.heuristic != "euclidean" and self.name not in LEARNED_HEURISTIC_PLANNERS:
            raise InputError(f"planner {self.name} does not take the learned heuristic; use one of "
                             f"{', '.join(LEARNED_HEURISTIC_PLANNERS)}")

    def build(self, scene: Scene, heuristic_scale=1.0, seed: int = 0) -> ob.Planner:
        """The planner for ``scene``: its objective (optimising planners), the scene's model (``fbnt`` and the
        learned heuristic, scaled by ``heuristic_scale`` or ``"auto"``), and the settings the learned heuristic
        needs (:func:`~fbnt_ompl.ompl.objectives.apply_heuristic_rules`)."""
        from fbnt_ompl.ompl.planners import make_planner
        from fbnt_ompl.ompl.objectives import apply_heuristic_rules, make_objective
        from fbnt_ompl.ompl.registry import OPTIMISING

        from fbnt_ompl.ompl.registry import FIELD_PLANNERS

        self.check()
        options = dict(self.options)
        if self.name in OPTIMISING:
            learned = scene.field("fbnt") if self.needs_model else None
            scale = scene.heuristic_scale(heuristic_scale, self.objective, seed) if self.heuristic == "fbnt" else 1.0
            options["objective"] = make_objective(scene, self.heuristic, learned, scale, self.name, self.objective)
            if self.heuristic == "fbnt-seed":
                from fbnt_ompl.ompl.seeding import FieldSeeder

                options["seeder"] = FieldSeeder(scene.si, learned, scene.world, scene.robot_radius,
                                                spacing=options.pop("seed_spacing", None))
                options["unseeded_objective"] = make_objective(scene, "euclidean", learned, 1.0, self.name,
                                                               self.objective)
        if self.name in FIELD_PLANNERS:
            options["model"] = scene.field(self.name)
            options.setdefault("repair", self.heuristic == "repair")
            if self.refine is not None:  # the field planners' descent refines with the same refiner
                options["refine"] = self.refine
        try:
            planner = make_planner(self.name, scene, **options)
        except ValueError as exc:
            raise InputError(str(exc)) from None
        apply_heuristic_rules(planner, self.name, self.heuristic)
        if self.refine and self.name not in FIELD_PLANNERS:
            planner.refine_with(scene.refiner())
        return planner
