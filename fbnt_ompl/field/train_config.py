"""Typed configuration of a field's training: the loop settings and, one section each, the terms of the loss.

:class:`TrainConfig` holds what the loop does (epochs, pairs, optimiser, schedules, budget) and one settings
section per loss term; the term itself (what it samples and what it penalises) is a class in
:mod:`fbnt_ompl.train.losses`. A term with a ``weight`` is on when that weight is above 0.

Settings from before the terms were declared (flat names such as ``td_weight``, and the removed ones of
:data:`REMOVED`) are read by :func:`migrate_train`, so that every stored checkpoint and older YAML file loads to
the config it was trained with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

from fbnt_ompl.core.errors import InputError


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise InputError(msg)


EIKONAL_FORMS = ("inverse", "paper")
"""Forms of the Eikonal residual: ``inverse`` (the default) and ``paper`` (eq. 8)."""


@dataclass
class EikonalConfig:
    """The Eikonal residual between the field's speed ``S = 1 / |grad T|`` and the target S* at both ends of a pair
    (paper eq. 8; :class:`fbnt_ompl.train.losses.eikonal.Eikonal`). Always on: it is the physics of the field."""

    form: str = "inverse"
    """``inverse``: ``(sqrt(S*/S) - 1)^2``, unbounded when the field is too slow; ``paper``: eq. 8,
    ``(sqrt(S/S*) - 1)^2``, bounded by 1 when the field is too slow (benchmarks/README.md, "Loss terms")."""

    def validate(self) -> "EikonalConfig":
        _check(self.form in EIKONAL_FORMS, f"eikonal.form '{self.form}': expected one of {', '.join(EIKONAL_FORMS)}")
        return self


@dataclass
class WeightedTerm:
    """Settings every weighted loss term has; the term is on when its weight is above 0."""

    section: ClassVar[str] = ""
    """The term's section of :class:`TrainConfig` (error messages name it)."""
    weight: float = 0.0
    """Weight of the term in the step's loss (0 = off)."""

    def validate(self):
        _check(self.weight >= 0 and math.isfinite(self.weight),
               f"{self.section}.weight {self.weight}: expected a number >= 0")
        return self


@dataclass
class LowerBoundConfig(WeightedTerm):
    """The Euclidean lower bound ``(relu(L - T) / (L + 0.1))^2`` with ``L = |qs - qg| / S*_max``: no path is faster
    than the straight line at the top speed (:class:`fbnt_ompl.train.losses.bounds.LowerBound`)."""

    section: ClassVar[str] = "lower_bound"
    weight: float = 1.0


@dataclass
class UpperBoundConfig(WeightedTerm):
    """Experimental. The sight-line upper bound ``(relu(T - c) / (c + 0.1))^2``, ``c`` the travel time under S* of
    a pair's straight segment where the robot can travel it (:class:`fbnt_ompl.train.losses.bounds.UpperBound`)."""

    section: ClassVar[str] = "upper_bound"
    weight: float = 0.0


@dataclass
class PathBoundConfig(WeightedTerm):
    """Experimental. The path upper bound ``(relu(T(a, b) - c) / (c + 0.1))^2`` on pairs along the mining rounds'
    refined paths, ``c`` the travel time along the path between them
    (:class:`fbnt_ompl.train.losses.bounds.PathBound`; needs mining)."""

    section: ClassVar[str] = "path_bound"
    weight: float = 0.0
    pairs: int = 500
    """Pairs of the bound per optimiser step."""
    chains: int = 0
    """Mining queries per round that the descent did not solve and that the planner's aids plan instead (subgoal
    chains through the current field's graph, fallback, boundary following); their refined paths join the bounds
    (0 = converged descents only)."""
    lower: float = 0.0
    """Factor ``lambda`` of the lower path bound ``(relu(lambda c - T(a, b)) / (c + 0.1))^2`` (0 = off)."""

    def validate(self) -> "PathBoundConfig":
        super().validate()
        _check(self.pairs >= 1, f"path_bound.pairs {self.pairs}: expected >= 1")
        _check(self.chains >= 0, f"path_bound.chains {self.chains}: expected >= 0")
        _check(0 <= self.lower < 1, f"path_bound.lower {self.lower}: expected in [0, 1)")
        return self


@dataclass
class SeamConfig(WeightedTerm):
    """Experimental, FB-NTFields only. Seam agreement ``(alpha beta)^2 sum_i w_i |Phi_i - Phi|^2`` at both ends of
    a pair: the subdomains blended at a point are pulled to one embedding
    (:class:`fbnt_ompl.train.losses.seam.Seam`)."""

    section: ClassVar[str] = "seam"
    weight: float = 0.0


@dataclass
class WallNormalConfig(WeightedTerm):
    """The wall-normal term ``(1.001 - S*) |S* grad_q T + n|^2`` at both ends of a pair, ``n`` the unit vector away
    from the nearest obstacle (TD-NTFields): in the slow band along walls the descent is turned away from the wall;
    in free space (S* = 1) the term vanishes (:class:`fbnt_ompl.train.losses.wall_normal.WallNormal`)."""

    section: ClassVar[str] = "wall_normal"
    weight: float = 0.1
    inward: bool = False
    """Experimental. One-sided form ``(1.001 - S*) relu(S* grad_q T . n)^2``: only a descent heading into the
    nearest wall is penalised, its component along the wall is free."""


@dataclass
class TDConfig(WeightedTerm):
    """Temporal-difference consistency of T along ``horizon`` guarded descent steps from a pair's start
    (:class:`fbnt_ompl.train.losses.td.TemporalDifference`)."""

    section: ClassVar[str] = "td"
    weight: float = 1.0
    pairs: int = 1500
    """Pairs of each batch that get a rollout (the first ones of the batch, which is shuffled)."""
    step: float = 0.3
    """Length in metres of one rollout step along ``-grad T / |grad T|``."""
    horizon: int = 4
    """Rollout steps per target (n-step TD)."""
    guard: float = 0.03
    """Robot clearance in metres the rollout's points are pushed back to, as the planner's guard does."""
    cost_points: int = 4
    """Points per step at which ``1/S`` is averaged for the step's travel time."""
    start: float = 0.1
    """Fraction of training after which the term is on (the field needs a rough shape first)."""

    def validate(self) -> "TDConfig":
        super().validate()
        _check(self.pairs >= 1, f"td.pairs {self.pairs}: expected >= 1")
        _check(self.step > 0, f"td.step {self.step}: expected a positive distance in metres")
        _check(self.horizon >= 1, f"td.horizon {self.horizon}: expected >= 1 step")
        _check(self.guard >= 0, f"td.guard {self.guard}: expected a distance >= 0 in metres")
        _check(self.cost_points >= 1, f"td.cost_points {self.cost_points}: expected >= 1")
        _check(0 <= self.start <= 1, f"td.start {self.start}: expected a fraction in [0, 1]")
        return self


@dataclass
class MiningConfig:
    """Pairs taken from descents of the field being trained (:mod:`fbnt_ompl.train.mining`): the loss is evaluated
    where the planner's descent goes."""

    fraction: float = 0.25
    """Fraction of each epoch's pairs taken from the last mining round (0 = off)."""
    every: int = 10
    """Epochs between mining rounds."""
    queries: int = 256
    """Descents per round (grown with the map like the epoch's pairs)."""
    start: float = 0.2
    """Fraction of training after which mining starts."""

    def validate(self) -> "MiningConfig":
        _check(0 <= self.fraction < 1, f"mining.fraction {self.fraction}: expected a fraction in [0, 1)")
        _check(self.every >= 1, f"mining.every {self.every}: expected >= 1 epoch")
        _check(self.queries >= 1, f"mining.queries {self.queries}: expected >= 1")
        _check(0 <= self.start <= 1, f"mining.start {self.start}: expected a fraction in [0, 1]")
        return self


@dataclass
class EarlyStopConfig:
    """A held-out loss after every epoch, and an optional stop when it no longer falls (measured in
    benchmarks/README.md, "Training cost")."""

    pairs: int = 0
    """Held-out pairs, drawn once from a stream of their own (so the training's own draws are unchanged); their loss
    is the mean of the per-pair terms at the final speed (:func:`fbnt_ompl.train.losses.pair_loss`), recorded after
    every epoch (0 = off)."""
    patience: int = 0
    """Stop after this many epochs in a row without the held-out loss falling below ``1 - min_delta`` x its best
    (0 = record only, never stop)."""
    min_delta: float = 0.01
    """Relative fall of the held-out loss that counts as progress."""
    start: float = 0.5
    """Fraction of training before which no stop is made (the progressive speed and the TD term's start change the
    loss before it)."""

    def validate(self) -> "EarlyStopConfig":
        _check(self.pairs >= 0, f"early_stop.pairs {self.pairs}: expected >= 0 (0 = off)")
        _check(self.patience >= 0, f"early_stop.patience {self.patience}: expected >= 0 epochs (0 = never stop)")
        _check(self.patience == 0 or self.pairs > 0,
               f"early_stop.patience {self.patience}: needs held-out pairs (early_stop.pairs > 0)")
        _check(0 <= self.min_delta < 1, f"early_stop.min_delta {self.min_delta}: expected a fraction in [0, 1)")
        _check(0 <= self.start <= 1, f"early_stop.start {self.start}: expected a fraction in [0, 1]")
        return self


TERMS = ("eikonal", "lower_bound", "upper_bound", "seam", "wall_normal", "td", "path_bound")
"""The loss terms' sections of :class:`TrainConfig`, in the order the step adds them."""


@dataclass
class TrainConfig:
    """Training loop (paper eq. 8), its sampling and schedules, and the settings of each loss term."""

    epochs: int = 200
    """Number of epochs; one epoch = the epoch's freshly sampled pairs (:func:`fbnt_ompl.train.trainer.epoch_pairs`)."""
    pairs_per_epoch: int = 40000
    """Least start/goal pairs per epoch."""
    pairs_per_m2: float = 125.0
    """Pairs per epoch per m^2 of free space: an epoch has ``max(pairs_per_epoch, pairs_per_m2 x free area)``
    pairs (0 = ``pairs_per_epoch``), at most ``max_pairs_per_epoch``; mining rounds grow in the same proportion."""
    max_pairs_per_epoch: int = 400_000
    """Most pairs per epoch (0 = no bound)."""
    batch_size: int = 4000
    """Pairs per optimiser step."""
    lr: float = 3e-3
    """Peak learning rate (AdamW, no weight decay)."""
    lr_final: float = 3e-4
    """Learning rate at the end of the cosine schedule (ignored when ``schedule`` is 'constant')."""
    schedule: str = "cosine"
    """Learning-rate schedule over steps: 'cosine' (with ``warmup_steps``) or 'constant'."""
    warmup_steps: int = 50
    """Linear warm-up steps of the cosine schedule."""
    grad_clip: float = 1.0
    """Clip of the gradient norm per step (0 = off)."""
    resample: bool = True
    """Draw fresh pairs every epoch; False = reuse the first epoch's pairs."""
    near_fraction: float = 0.4
    """Fraction of points drawn from the band of robot clearance in [-0.05, d_max + 0.2] metres (near obstacles)."""
    inside_fraction: float = 0.05
    """Fraction of points inside obstacles (negative distance), where the speed is at its floor."""
    local_fraction: float = 0.6
    """Fraction of pairs whose goal is start + random direction x U(0, local_extent); the rest are global."""
    local_extent: float = 3.0
    """Largest start-goal distance in metres of local pairs."""
    progressive_start: float = 0.3
    """Progressive speed (P-NTFields): the terms train against ``a S* + (1 - a) S*_max``, ``a`` rising linearly
    from ``progressive_start`` to 1 over the first ``progressive_fraction`` of training (1 = off)."""
    progressive_fraction: float = 0.5
    """Fraction of training over which the progressive speed reaches the true target."""
    time_budget_s: float = 0.0
    """Training budget in CPU seconds of the training process (0 = off: ``epochs`` decide). When set, epochs run
    until the budget is spent and every schedule (learning rate, progressive speed, TD and mining starts) follows
    the fraction of the budget spent instead of the fraction of the steps."""
    rollback: float = 3.0
    """Restore the best state when an epoch's loss exceeds ``rollback`` x the best epoch loss (0 = off)."""
    seed: int = 0
    """Seed of the sampled pairs, mining queries and rollouts."""
    threads: int = 1
    """torch CPU threads (0 = leave torch's default)."""
    mining: MiningConfig = field(default_factory=MiningConfig)
    """Pairs mined from the field's own descents."""
    early_stop: EarlyStopConfig = field(default_factory=EarlyStopConfig)
    """The held-out loss after every epoch and the stop on it."""
    eikonal: EikonalConfig = field(default_factory=EikonalConfig)
    """The Eikonal residual (eq. 8)."""
    lower_bound: LowerBoundConfig = field(default_factory=LowerBoundConfig)
    """The Euclidean lower bound."""
    upper_bound: UpperBoundConfig = field(default_factory=UpperBoundConfig)
    """The sight-line upper bound (experimental)."""
    seam: SeamConfig = field(default_factory=SeamConfig)
    """Seam agreement of the blended subdomains (experimental)."""
    wall_normal: WallNormalConfig = field(default_factory=WallNormalConfig)
    """The wall-normal term."""
    td: TDConfig = field(default_factory=TDConfig)
    """The temporal-difference term."""
    path_bound: PathBoundConfig = field(default_factory=PathBoundConfig)
    """The path upper bound (experimental)."""

    def validate(self) -> "TrainConfig":
        _check(self.epochs >= 0, f"epochs {self.epochs}: expected >= 0")
        _check(self.pairs_per_epoch >= 1, f"pairs_per_epoch {self.pairs_per_epoch}: expected >= 1")
        _check(self.pairs_per_m2 >= 0 and math.isfinite(self.pairs_per_m2),
               f"pairs_per_m2 {self.pairs_per_m2}: expected a number >= 0")
        _check(self.max_pairs_per_epoch >= 0, f"max_pairs_per_epoch {self.max_pairs_per_epoch}: expected >= 0")
        _check(self.batch_size >= 1, f"batch_size {self.batch_size}: expected >= 1")
        _check(self.lr > 0, f"lr {self.lr}: expected > 0")
        _check(self.lr_final > 0, f"lr_final {self.lr_final}: expected > 0")
        _check(self.schedule in ("cosine", "constant"), f"schedule '{self.schedule}': expected 'cosine' or 'constant'")
        _check(self.warmup_steps >= 0, f"warmup_steps {self.warmup_steps}: expected >= 0")
        _check(self.grad_clip >= 0, f"grad_clip {self.grad_clip}: expected >= 0")
        for name in ("near_fraction", "inside_fraction", "local_fraction"):
            v = getattr(self, name)
            _check(0 <= v <= 1, f"{name} {v}: expected a fraction in [0, 1]")
        _check(self.near_fraction + self.inside_fraction <= 1,
               f"near_fraction + inside_fraction = {self.near_fraction + self.inside_fraction}: expected <= 1")
        _check(self.local_extent > 0, f"local_extent {self.local_extent}: expected a positive distance in metres")
        _check(0 < self.progressive_start <= 1, f"progressive_start {self.progressive_start}: expected in (0, 1]")
        _check(0 < self.progressive_fraction <= 1,
               f"progressive_fraction {self.progressive_fraction}: expected in (0, 1]")
        _check(self.time_budget_s >= 0 and math.isfinite(self.time_budget_s),
               f"time_budget_s {self.time_budget_s}: expected seconds >= 0 (0 = off)")
        _check(self.rollback == 0 or self.rollback > 1, f"rollback {self.rollback}: expected 0 (off) or > 1")
        _check(self.threads >= 0, f"threads {self.threads}: expected >= 0")
        self.mining.validate()
        self.early_stop.validate()
        for name in TERMS:
            getattr(self, name).validate()
        _check(self.path_bound.weight == 0 or self.mining.fraction > 0,
               f"path_bound.weight {self.path_bound.weight}: needs mining (mining.fraction > 0)")
        return self


LEGACY_TRAIN = {
    "loss": "eikonal.form",
    "lower_bound_weight": "lower_bound.weight",
    "upper_bound_weight": "upper_bound.weight",
    "path_bound_weight": "path_bound.weight",
    "path_bound_pairs": "path_bound.pairs",
    "path_bound_chains": "path_bound.chains",
    "path_bound_lower": "path_bound.lower",
    "seam_weight": "seam.weight",
    "wall_normal_weight": "wall_normal.weight",
    "wall_normal_inward": "wall_normal.inward",
    "td_weight": "td.weight",
    "td_pairs": "td.pairs",
    "td_step": "td.step",
    "td_horizon": "td.horizon",
    "td_guard": "td.guard",
    "td_cost_points": "td.cost_points",
    "td_from": "td.start",
    "mine_fraction": "mining.fraction",
    "mine_every": "mining.every",
    "mine_queries": "mining.queries",
    "mine_from": "mining.start",
}
"""Flat training settings of configs written before the terms were declared -> their section and name now."""

REMOVED = {
    ("train", "time_weight"): 0.0,
    ("train", "td_directions"): 0,
    ("train", "weight_decay"): 0.0,
    ("train", "paper_weight"): None,
    ("decomposition", "min_free_fraction"): 0.0,
    ("speed", "margin"): 0.0,
}
"""Settings that were removed, with the value that behaves as today's code does (None: ignored whatever its value,
as ``paper_weight`` outside the removed 'mixed' form was). A stored config with another value was trained by code
this version no longer has: it is refused. Their measurements: benchmarks/README.md, "Loss terms"."""

REMOVED_FORMS = ("symmetric", "mixed", "log")
"""Removed forms of the Eikonal residual (measured in benchmarks/README.md, "Loss terms")."""


def migrate_train(section: str, data: dict, where: str = "config") -> dict:
    """A config section as written by any version -> today's names (a new dict; today's form passes unchanged).

    Flat training names move into their sections (:data:`LEGACY_TRAIN`); removed settings (:data:`REMOVED`) are
    dropped when they hold the value that behaves as today's code, else refused with an :class:`InputError`."""
    out = dict(data)
    for (sec, name), same in REMOVED.items():
        if sec == section and name in out:
            value = out.pop(name)
            if same is not None and value != same:
                raise InputError(f"{where}: {section}.{name} {value!r} was removed from this version (only "
                                 f"{same!r} is supported; see benchmarks/README.md, 'Loss terms')")
    if section != "train":
        return out
    if out.get("loss") in REMOVED_FORMS:
        raise InputError(f"{where}: train.loss '{out['loss']}' was removed from this version (expected "
                         f"eikonal.form {' or '.join(EIKONAL_FORMS)}; see benchmarks/README.md, 'Loss terms')")
    for old, new in LEGACY_TRAIN.items():
        if old in out:
            sec, name = new.split(".")
            sub = out.get(sec, {})
            if not isinstance(sub, dict):
                raise InputError(f"{where}: train.{sec}: expected a mapping of its settings")
            out[sec] = {**sub, name: out.pop(old)}
    return out
