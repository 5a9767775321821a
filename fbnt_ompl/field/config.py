"""Typed configuration of an FB-NTFields time field: decomposition, network, speed model, training.

Every value is checked by ``validate()``; bad values raise :class:`~fbnt_ompl.core.errors.InputError`
with a one-line message naming the field. ``FieldConfig.to_dict``/``from_dict`` give a plain dict
(JSON- and ``torch.load(weights_only=True)``-safe) for checkpoints.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Optional

from fbnt_ompl.core.errors import InputError


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise InputError(msg)


@dataclass
class DecompositionConfig:
    """How the map bounds are split into overlapping box subdomains (paper Sec. III-A)."""

    subdomains: Optional[tuple[int, ...]] = None
    """Number of subdomains per axis, e.g. ``(8, 8)``; None = derived from ``target_width``."""
    target_width: float = 3.0
    """Core cell width in metres used when ``subdomains`` is None (cells per axis = ceil(extent / width))."""
    bounds: str = "free"
    """Region split into the grid: 'map' (the map bounds) or 'free' (bounding box of the free cells plus one
    cell, inside the map bounds; spends no subdomains on the empty canvas around a floor plan)."""
    overlap: float = 0.25
    """Fraction of the core cell width each box extends beyond its core cell on every side; in (0, 0.5],
    so a point lies in at most 2 boxes per axis (2^d in all)."""
    window: str = "gaussian"
    """Window function: ``gaussian`` (truncated Gaussian, shifted to vanish at the box edge) or ``cosine``."""
    window_sigma: float = 0.5
    """Gaussian window standard deviation as a fraction of the box half-width."""
    window_power: float = 2.0
    """Exponent applied to the per-axis window; 2 makes the window's derivative vanish at the box edge (C^1)."""
    min_free_fraction: float = 0.0
    """Subdomains whose box has at most this fraction of free cells are dropped (0 = drop only boxes with no free cell)."""
    coarse_width: float = 0.0
    """Core cell width in metres of a coarse level under the subdomains (FBPINNs' multilevel decomposition,
    Dolean et al. 2024): a second grid over the same region, with the same overlap and windows and encoders of the
    same size, whose blended embedding is added to the fine level's, ``Phi = Phi_fine + Phi_coarse``. It is
    continuous across the fine level's seams. 0 = one level (the paper); else wider than the fine cells."""

    def validate(self, dim: Optional[int] = None) -> "DecompositionConfig":
        if self.subdomains is not None:
            sub = tuple(int(n) for n in self.subdomains)
            _check(len(sub) > 0 and all(n >= 1 for n in sub),
                   f"subdomains {list(self.subdomains)}: expected at least one subdomain per axis")
            _check(dim is None or len(sub) == dim, f"subdomains {list(sub)}: expected {dim} numbers for a {dim}D map")
            self.subdomains = sub
        _check(self.target_width > 0 and math.isfinite(self.target_width),
               f"target_width {self.target_width}: expected a positive width in metres")
        _check(self.bounds in ("map", "free"), f"bounds '{self.bounds}': expected 'map' or 'free'")
        _check(0 < self.overlap <= 0.5, f"overlap {self.overlap}: expected a fraction in (0, 0.5]")
        _check(self.window in ("gaussian", "cosine"), f"window '{self.window}': expected 'gaussian' or 'cosine'")
        _check(self.window_sigma > 0, f"window_sigma {self.window_sigma}: expected > 0")
        _check(self.window_power >= 1, f"window_power {self.window_power}: expected >= 1")
        _check(0 <= self.min_free_fraction < 1, f"min_free_fraction {self.min_free_fraction}: expected in [0, 1)")
        _check(self.coarse_width == 0 or (math.isfinite(self.coarse_width) and self.coarse_width > 0
                                          and (self.subdomains is not None or self.coarse_width > self.target_width)),
               f"coarse_width {self.coarse_width}: expected 0 (one level) or a width in metres larger than "
               f"target_width {self.target_width}")
        return self


@dataclass
class ModelConfig:
    """Subdomain encoders (Fourier features + SIREN) and the time head (paper Sec. III-B to III-D: normalisation, Fourier features, weighted average, LogSumExp time generator)."""

    fourier_features: int = 12
    """Number p of random frequencies c per subdomain; the encoder input has 2p features (cos, sin)."""
    fourier_scale: float = 0.5
    """Standard deviation of the frequencies c (cycles per normalised subdomain width). 0.5 learnt a constant-speed
    field ~3x more accurately than 1.0 in the same steps; the sine layers still make higher frequencies."""
    hidden: tuple[int, ...] = (20, 20)
    """Widths of the sine layers of each subdomain SIREN."""
    embedding: int = 32
    """Dimension k of the latent embedding Phi(q) (output of a linear last layer). T is a smooth L-infinity
    distance between embeddings, and a geodesic metric with many walls needs many coordinates to be embedded
    without leaks; on the cabin plan (TD on) k = 32 with sine layers of 20 solved the descent alone on 61 %
    of 200 queries where k = 16 with layers of 24 (the same parameter count) solved 35 %."""
    omega: float = 1.0
    """Sine frequency factor omega in sin(omega (W x + b)) of the hidden layers."""
    alpha: float = 3.0
    """Scale alpha of the LogSumExp time generator in metres of free-space travel (T is reported in these units).
    The smooth max averages the k dims while beta |Delta_j| << 1 and picks the largest when beta |Delta_j| >> log k;
    alpha = beta = 3 gave 2.5% median error of T on a constant-speed test map where alpha = 1, beta = 10 gave 8%."""
    beta: float = 3.0
    """Sharpness beta of the LogSumExp (smooth L-infinity) of the time generator."""
    groups: int = 1
    """Groups G of the embedding's k coordinates in the time generator: ``T = alpha / G sum_g (logsumexp(beta
    |Phi_g(qs) - Phi_g(qg)|) - log(k / G))``, a sum of smooth L-infinity distances over consecutive groups of k / G
    coordinates (an l1 of l-infinity, which keeps the triangle inequality of a metric; TD-NTFields sums 16 groups).
    1 = the paper's single smooth maximum; k must be a multiple of G."""
    seed: int = 0
    """Seed of the random frequencies and the initial weights."""

    def validate(self) -> "ModelConfig":
        _check(self.fourier_features >= 1, f"fourier_features {self.fourier_features}: expected >= 1")
        _check(self.fourier_scale > 0, f"fourier_scale {self.fourier_scale}: expected > 0")
        self.hidden = tuple(int(h) for h in self.hidden)
        _check(all(h >= 1 for h in self.hidden), f"hidden {list(self.hidden)}: expected positive layer widths")
        _check(self.embedding >= 1, f"embedding {self.embedding}: expected >= 1")
        _check(self.omega > 0, f"omega {self.omega}: expected > 0")
        _check(self.alpha > 0, f"alpha {self.alpha}: expected > 0")
        _check(self.beta > 0, f"beta {self.beta}: expected > 0")
        _check(self.groups >= 1 and self.embedding % self.groups == 0,
               f"groups {self.groups}: expected a divisor of embedding {self.embedding}")
        return self


@dataclass
class SingleNetConfig:
    """The single network over the whole map of NTFields and P-NTFields (used when ``FieldConfig.method`` is
    ``ntfields`` or ``pntfields``; :mod:`fbnt_ompl.field.single`).

    An encoder f (optional Fourier features, a linear layer, residual blocks, a linear layer) maps each end,
    in map-normalised coordinates, to features; a symmetric operator joins f(qs) and f(qg) (their elementwise
    max and min); a generator (residual blocks, two linear layers) gives ``tau = sigmoid(0.1 y)`` in (0, 1);
    ``T = |qs - qg| / tau`` (NTFields, Ni and Qureshi 2023; P-NTFields, Ni and Qureshi 2023). The defaults are
    those of :func:`method_config` for ``ntfields``; ``width`` 0 takes the width that gives ``parameters``.
    """

    parameters: int = 69_000
    """Target trainable parameter count (the paper's ablation: NTFields 69k-441k, P-NTFields 74k-453k); the
    width is the one whose count comes closest. Ignored when ``width`` is set."""
    width: int = 0
    """Encoder width h (the generator is 2h wide); 0 = from ``parameters``."""
    encoder_blocks: int = 4
    """Residual blocks of the encoder (NTFields 4, P-NTFields 2)."""
    generator_blocks: int = 6
    """Residual blocks of the generator (NTFields 6, P-NTFields 3)."""
    generator_input_layer: bool = True
    """A linear layer with activation before the generator's blocks (NTFields yes, P-NTFields no)."""
    activation: str = "elu"
    """'elu' (NTFields) or 'softplus' (P-NTFields, sharpness 10)."""
    symmetric: str = "max"
    """Symmetric operator: 'max' (elementwise max and min, NTFields) or 'smooth' (log-sum-exp max and min with
    sharpness 10, P-NTFields)."""
    fourier_features: int = 0
    """Random Fourier features of the normalised input (0 = the raw coordinates, NTFields; 128 in P-NTFields)."""
    fourier_scale: float = 0.5
    """Standard deviation of their frequencies (cycles per map width; P-NTFields 0.5)."""
    viscosity: float = 0.0
    """Viscosity gamma of P-NTFields: the loss matches ``1 / (1/S + gamma Laplacian(tau))`` (Laplacian in
    map-normalised coordinates) to the target speed (0 = off, NTFields; 0.001 in P-NTFields)."""

    def validate(self) -> "SingleNetConfig":
        _check(self.parameters >= 100, f"parameters {self.parameters}: expected at least 100")
        _check(self.width >= 0, f"width {self.width}: expected >= 0 (0 = from parameters)")
        _check(self.encoder_blocks >= 0, f"encoder_blocks {self.encoder_blocks}: expected >= 0")
        _check(self.generator_blocks >= 0, f"generator_blocks {self.generator_blocks}: expected >= 0")
        _check(self.activation in ("elu", "softplus"), f"activation '{self.activation}': expected 'elu' or 'softplus'")
        _check(self.symmetric in ("max", "smooth"), f"symmetric '{self.symmetric}': expected 'max' or 'smooth'")
        _check(self.fourier_features >= 0, f"fourier_features {self.fourier_features}: expected >= 0")
        _check(self.fourier_scale > 0, f"fourier_scale {self.fourier_scale}: expected > 0")
        _check(self.viscosity >= 0, f"viscosity {self.viscosity}: expected >= 0")
        return self


SHARPNESS = 10.0
"""Sharpness of P-NTFields' Softplus activation and of its smooth max/min."""

METHODS = ("fbnt", "ntfields", "pntfields")
"""Field representations: FB-NTFields (subdomain encoders, the default) and the single-network baselines."""


@dataclass
class SpeedConfig:
    """Target speed S* = TSDF^2 (2 - TSDF)^2 with TSDF = s_const/d_max * clip(d_obs - r, d_min, d_max) (paper Sec. III-E, TSDF equation).

    ``d_obs - r`` is the clearance of the robot surface in metres. Below ``d_min`` the speed is constant
    at its floor S*(s_const d_min/d_max) > 0: the floor keeps the loss of eq. 8 finite (it divides by S*)
    and fixes how slow the band along walls (and the inside of obstacles) is. A smaller ``d_min`` makes
    that band slower, so time-optimal paths keep a larger safety margin, at the price of a stiffer field;
    a larger ``d_min`` raises the floor, crossing near walls gets cheaper and paths may hug walls more
    (no repulsion below ``d_min`` at all, only between ``d_min`` and ``d_max``).
    """

    d_min: float = 0.02
    """Lower clip of the robot clearance in metres (> 0); see the class docstring for its effect on margins."""
    d_max: float = 0.3
    """Upper clip in metres: beyond this clearance the speed is the free-space speed."""
    margin: float = 0.0
    """Extra safety distance in metres added to the robot radius in the speed model (clearance = d_obs - r - margin).
    Paths then keep away from walls by about the field's own smoothing error; it also slows passages narrower
    than 2 (r + margin + d_min)."""
    s_const: float = 1.0
    """TSDF scale; with 1 the free-space speed is 1 m per time unit (S* maximal at TSDF = 1)."""

    def validate(self) -> "SpeedConfig":
        _check(self.d_min > 0, f"d_min {self.d_min}: expected a positive distance in metres")
        _check(self.d_max > self.d_min, f"d_max {self.d_max}: expected a distance above d_min={self.d_min}")
        _check(self.margin >= 0, f"margin {self.margin}: expected a distance >= 0 in metres")
        _check(0 < self.s_const <= 2, f"s_const {self.s_const}: expected in (0, 2] (TSDF above 2 reverses the speed)")
        return self


@dataclass
class TrainConfig:
    """Training loop (paper eq. 8) and the additions that help it converge; each is switchable."""

    epochs: int = 200
    """Number of epochs; one epoch = ``pairs_per_epoch`` freshly sampled pairs."""
    pairs_per_epoch: int = 40000
    """Start/goal pairs per epoch."""
    batch_size: int = 4000
    """Pairs per optimiser step."""
    lr: float = 3e-3
    """Peak learning rate (AdamW)."""
    lr_final: float = 3e-4
    """Learning rate at the end of the cosine schedule (ignored when ``schedule`` is 'constant')."""
    schedule: str = "cosine"
    """Learning-rate schedule over steps: 'cosine' (with ``warmup_steps``) or 'constant'."""
    warmup_steps: int = 50
    """Linear warm-up steps of the cosine schedule."""
    weight_decay: float = 0.0
    """AdamW weight decay."""
    grad_clip: float = 1.0
    """Clip of the gradient norm per step (0 = off)."""
    resample: bool = True
    """Draw fresh pairs every epoch (re-pairing); False = reuse the first epoch's pairs."""
    near_fraction: float = 0.4
    """Fraction of points drawn from the band of robot clearance in [-0.05, d_max + 0.2] metres (near obstacles)."""
    inside_fraction: float = 0.05
    """Fraction of points allowed inside obstacles (negative distance), where the speed is at its floor."""
    local_fraction: float = 0.6
    """Fraction of pairs whose goal is start + random direction x U(0, local_extent) (local pairs); rest global."""
    local_extent: float = 3.0
    """Largest start-goal distance in metres of local pairs."""
    loss: str = "inverse"
    """'paper' = (sqrt(S/S*) - 1)^2 (eq. 8); 'inverse' = (sqrt(S*/S) - 1)^2; 'symmetric' = their sum;
    'mixed' = inverse + ``paper_weight`` x paper; 'log' = (log sqrt(S/S*))^2 (unbounded both ways).
    Measured on small_house (robot 0.2 m): eq. 8 is bounded by 1 when the field is too slow and training fell
    into that trivial minimum (|grad T| S* ~ 14 in free space instead of 1); 'symmetric' still came out ~3x
    too slow; 'inverse' (the form of the earlier FB-NTFields prototype) gave |grad T| S* within ~0.27 of 1;
    'log' made the whole field slower (median T error against FMM 0.15 instead of 0.03)."""
    paper_weight: float = 0.1
    """Weight of the eq.-8 term in the 'mixed' loss (it penalises a field that is too fast, e.g. leaky walls)."""
    lower_bound_weight: float = 1.0
    """Weight of the Euclidean lower-bound penalty ``(relu(|qs - qg| / S*_max - T) / (|qs - qg| / S*_max + 0.1))^2``
    (0 = off). The speed model caps the speed at S*_max, so the true travel time is at least the straight-line
    distance over S*_max (NTFields builds the same bound in as T = |qs - qg| / tau with tau < 1). Without it the
    Eikonal loss alone let the embedding fold: distant points got nearly equal embeddings (T 2.6 m where FMM
    gives 10 m on small_house) and descents stalled far from each other."""
    upper_bound_weight: float = 0.0
    """Weight of the sight-line upper bound ``(relu(T - c) / (c + 0.1))^2`` (0 = off): for a pair whose straight
    segment the robot can travel (clearance >= 0 at the validator's resolution), ``c`` is that segment's travel
    time under S*, and the optimal time is at most ``c`` (the local constraint of quasimetric RL, Wang et al. 2023;
    no solver). With the Euclidean lower bound it pins T along sight lines and caps over-estimation."""
    path_bound_weight: float = 0.0
    """Weight of the path upper bound ``(relu(T(a, b) - c) / (c + 0.1))^2`` (0 = off; needs mining): each mining
    round refines its converged descents under the travel-time objective (:mod:`fbnt_ompl.descent.refine`), and
    pairs ``a, b`` along such a path get ``c``, the travel time under S* along the path between them. Any path's
    time bounds the optimal time from above (H-NTFields' roadmap bounds; no solver), and a refined path's is close
    to it, so the term caps T's over-estimation at range, where sight lines do not reach."""
    path_bound_pairs: int = 500
    """Pairs of the path upper bound per optimiser step."""
    path_bound_chains: int = 0
    """With the path bound: up to this many mining queries per round that the descent did not solve are planned
    by the planner's aids instead (subgoal chains through the current field's subgoal graph, rebuilt every fourth
    round, then fallback and boundary following), and their refined paths join the bounds (0 = converged descents
    only). These are the long queries where the field is wrong; the paths come from the field and its aids, not
    from a solver."""
    path_bound_lower: float = 0.0
    """With the path bound: also ``(relu(lambda c - T(a, b)) / (c + 0.1))^2``, T at least ``lambda`` times the
    path's time (0 = off). A refined path takes a few per cent more than the optimum, so ``lambda`` = 0.9 bounds
    the optimal time from below on pairs of all but poor paths; it lifts T where it under-estimates."""
    seam_weight: float = 0.0
    """Weight of the seam-agreement penalty ``(alpha beta)^2 sum_i w_i |Phi_i - Phi|^2`` at both ends of each pair
    (0 = off; FB-NTFields only): the subdomains blended at a point are pulled to one embedding, which bounds the
    window-gradient term of grad Phi that turns grad T without changing its length."""
    wall_normal_weight: float = 0.1
    """Weight of the wall-normal term ``(1.001 - S*) |S* grad_q T + n|^2`` at both ends of each pair (0 = off, as
    in the paper; TD-NTFields, ruiqini/ntrl-demo, 0.1 its ratio to the Eikonal loss there), ``n`` the unit vector
    away from the nearest obstacle (the gradient of the signed distance) and ``S*`` the blended target speed:
    inside the slow band along walls the descent ``-grad T`` is turned away from the wall, towards faster travel;
    in free space (S* = 1) the term vanishes. Its effect on every suite map: ``benchmarks/README.md``."""
    wall_normal_inward: bool = False
    """One-sided wall-normal term: ``(1.001 - S*) relu(S* grad_q T . n)^2`` penalises only a descent heading into
    the nearest wall and leaves its component along the wall free (the full term also pulls ``-grad T`` onto
    ``n`` in corridors whose whole width is the slow band, where the optimal direction runs along the walls)."""
    progressive_start: float = 0.3
    """Progressive speed (P-NTFields): train against a S* + (1 - a) S*_max with a rising linearly from
    ``progressive_start`` to 1 over the first ``progressive_fraction`` of the steps (1 = off). On small_house
    (120 epochs) it cut unconverged descents from 22 to 8 of 100 queries and raised success from 59 to 69 %."""
    progressive_fraction: float = 0.5
    """Fraction of the steps over which the progressive speed reaches the true target."""
    time_weight: float = 0.0
    """Per-pair loss weight exp(-time_weight T) (0 = off; >0 de-emphasises far pairs)."""
    mine_fraction: float = 0.25
    """Fraction of each epoch's pairs taken from descents of the field being trained
    (:mod:`fbnt_ompl.train.mining`; 0 = off). They concentrate the loss where descents stall."""
    mine_every: int = 10
    """Epochs between mining rounds (each round runs ``mine_queries`` compiled descents)."""
    mine_queries: int = 256
    """Descents per mining round."""
    mine_from: float = 0.2
    """Fraction of the steps after which mining starts (the field needs a rough shape first)."""
    td_weight: float = 1.0
    """Weight of the temporal-difference term (:mod:`fbnt_ompl.train.losses.td`; 0 = off): T at a pair's start must
    exceed T after ``td_horizon`` guarded descent steps by the travel time of those steps."""
    td_pairs: int = 1500
    """Pairs of each batch that get a TD rollout (the first ones of the batch, which is shuffled)."""
    td_step: float = 0.3
    """Length in metres of one rollout step (the descent direction -grad T / |grad T|)."""
    td_horizon: int = 4
    """Rollout steps per TD target (n-step TD: longer horizons see broader spurious minima)."""
    td_directions: int = 0
    """Extra random first-step directions per TD pair (0 = the descent direction only); the target is the
    smallest over all (Bellman optimality over the first step instead of the descent's own step)."""
    td_guard: float = 0.03
    """Clearance margin in metres the rollout's points are pushed back to, as the planner's guard does."""
    td_cost_points: int = 4
    """Points per step at which 1/S is averaged for the step's travel time."""
    td_from: float = 0.1
    """Fraction of the steps after which the TD term is switched on (the field needs a rough shape first)."""
    pairs_per_m2: float = 125.0
    """Training budget that grows with the map: an epoch has ``max(pairs_per_epoch, pairs_per_m2 x free area)``
    pairs (0 = fixed ``pairs_per_epoch``), at most ``max_pairs_per_epoch``; mining rounds grow in the same
    proportion. 125 is a compute budget: about 30 min for 1,000 m^2 free on one core of the project's machine
    (Willow Garage 1,677 s, MIT building 31 1,309 s). Against 180 the planner's success stayed at 100 % in every
    range bin on the five maps it changes; the field's own descent (without subgoal chains) is lower on some
    (Atkinson 56 -> 34 %, Auburn 94 -> 80.5 %), the same on others (``benchmarks/README_field.md``)."""
    max_pairs_per_epoch: int = 400_000
    """Upper bound on an epoch's pairs: a bound on training time (about 60 us per pair and epoch on one CPU core,
    so 200 epochs of 400k pairs take about 1.4 h); it reaches only maps above 3,200 m^2 of free space at the
    default ``pairs_per_m2``. 0 = no bound."""
    time_budget_s: float = 0.0
    """Training budget in CPU seconds of the training process (0 = off: ``epochs`` decide; CPU time, so that
    other jobs sharing the cores do not shrink it; with one torch thread it is the wall time of a quiet machine).
    When set, training runs epochs until the budget is spent (``epochs`` is ignored) and every schedule (learning
    rate, progressive speed, when TD and mining start) follows the fraction of the budget spent instead of the
    fraction of the steps: the same compute for every representation (``benchmarks/paper_tables.py``)."""
    rollback: float = 3.0
    """Restore the best state when an epoch's loss exceeds ``rollback`` x the best epoch loss (0 = off)."""
    seed: int = 0
    """Seed of the sampled pairs."""
    threads: int = 1
    """torch CPU threads (0 = leave torch's default). 1 is fastest for these small batched matmuls on a
    2-core machine (measured: ~10x faster than 2 threads when another process shares the cores)."""

    def validate(self) -> "TrainConfig":
        _check(self.epochs >= 0, f"epochs {self.epochs}: expected >= 0")
        _check(self.pairs_per_epoch >= 1, f"pairs_per_epoch {self.pairs_per_epoch}: expected >= 1")
        _check(self.batch_size >= 1, f"batch_size {self.batch_size}: expected >= 1")
        _check(self.lr > 0, f"lr {self.lr}: expected > 0")
        _check(self.lr_final > 0, f"lr_final {self.lr_final}: expected > 0")
        _check(self.schedule in ("cosine", "constant"), f"schedule '{self.schedule}': expected 'cosine' or 'constant'")
        _check(self.warmup_steps >= 0, f"warmup_steps {self.warmup_steps}: expected >= 0")
        _check(self.weight_decay >= 0, f"weight_decay {self.weight_decay}: expected >= 0")
        _check(self.grad_clip >= 0, f"grad_clip {self.grad_clip}: expected >= 0")
        for name in ("near_fraction", "inside_fraction", "local_fraction"):
            v = getattr(self, name)
            _check(0 <= v <= 1, f"{name} {v}: expected a fraction in [0, 1]")
        _check(self.near_fraction + self.inside_fraction <= 1,
               f"near_fraction + inside_fraction = {self.near_fraction + self.inside_fraction}: expected <= 1")
        _check(self.local_extent > 0, f"local_extent {self.local_extent}: expected a positive distance in metres")
        _check(self.loss in ("paper", "inverse", "symmetric", "mixed", "log"),
               f"loss '{self.loss}': expected 'paper', 'inverse', 'symmetric', 'mixed' or 'log'")
        _check(self.paper_weight >= 0, f"paper_weight {self.paper_weight}: expected >= 0")
        _check(self.lower_bound_weight >= 0, f"lower_bound_weight {self.lower_bound_weight}: expected >= 0")
        _check(self.upper_bound_weight >= 0, f"upper_bound_weight {self.upper_bound_weight}: expected >= 0")
        _check(self.seam_weight >= 0, f"seam_weight {self.seam_weight}: expected >= 0")
        _check(self.wall_normal_weight >= 0, f"wall_normal_weight {self.wall_normal_weight}: expected >= 0")
        _check(0 < self.progressive_start <= 1, f"progressive_start {self.progressive_start}: expected in (0, 1]")
        _check(0 < self.progressive_fraction <= 1,
               f"progressive_fraction {self.progressive_fraction}: expected in (0, 1]")
        _check(self.time_weight >= 0, f"time_weight {self.time_weight}: expected >= 0")
        _check(self.path_bound_weight >= 0, f"path_bound_weight {self.path_bound_weight}: expected >= 0")
        _check(self.path_bound_pairs >= 1, f"path_bound_pairs {self.path_bound_pairs}: expected >= 1")
        _check(self.path_bound_chains >= 0, f"path_bound_chains {self.path_bound_chains}: expected >= 0")
        _check(0 <= self.path_bound_lower < 1, f"path_bound_lower {self.path_bound_lower}: expected in [0, 1)")
        _check(self.path_bound_weight == 0 or self.mine_fraction > 0,
               f"path_bound_weight {self.path_bound_weight}: needs mining (mine_fraction > 0)")
        _check(0 <= self.mine_fraction < 1, f"mine_fraction {self.mine_fraction}: expected a fraction in [0, 1)")
        _check(self.mine_every >= 1, f"mine_every {self.mine_every}: expected >= 1 epoch")
        _check(self.mine_queries >= 1, f"mine_queries {self.mine_queries}: expected >= 1")
        _check(0 <= self.mine_from <= 1, f"mine_from {self.mine_from}: expected a fraction in [0, 1]")
        _check(self.td_weight >= 0, f"td_weight {self.td_weight}: expected >= 0")
        _check(self.td_pairs >= 1, f"td_pairs {self.td_pairs}: expected >= 1")
        _check(self.td_step > 0, f"td_step {self.td_step}: expected a positive distance in metres")
        _check(self.td_horizon >= 1, f"td_horizon {self.td_horizon}: expected >= 1 step")
        _check(self.td_directions >= 0, f"td_directions {self.td_directions}: expected >= 0")
        _check(self.td_guard >= 0, f"td_guard {self.td_guard}: expected a distance >= 0 in metres")
        _check(self.td_cost_points >= 1, f"td_cost_points {self.td_cost_points}: expected >= 1")
        _check(0 <= self.td_from <= 1, f"td_from {self.td_from}: expected a fraction in [0, 1]")
        _check(self.pairs_per_m2 >= 0 and math.isfinite(self.pairs_per_m2),
               f"pairs_per_m2 {self.pairs_per_m2}: expected a number >= 0")
        _check(self.max_pairs_per_epoch >= 0, f"max_pairs_per_epoch {self.max_pairs_per_epoch}: expected >= 0")
        _check(self.time_budget_s >= 0 and math.isfinite(self.time_budget_s),
               f"time_budget_s {self.time_budget_s}: expected seconds >= 0 (0 = off)")
        _check(self.rollback == 0 or self.rollback > 1, f"rollback {self.rollback}: expected 0 (off) or > 1")
        _check(self.threads >= 0, f"threads {self.threads}: expected >= 0")
        return self


def _typed(section: str, name: str, value, default):
    """``value`` of setting ``name`` as the type of its ``default`` (InputError when it is not one)."""
    def bad(expected: str):
        return InputError(f"{section}.{name} {value!r}: expected {expected}")

    if isinstance(value, list):
        value = tuple(value)
    if default is None and name == "subdomains":  # optional counts per axis
        default = (1,)
        if value is None:
            return None
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise bad("true or false")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not (isinstance(value, int) or (isinstance(value, float) and value.is_integer())):
            raise bad("a whole number")
        return int(value)
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise bad("a finite number")
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise bad("a string")
        return value
    if isinstance(default, tuple):
        if not isinstance(value, tuple) or not value:
            raise bad("a list")
        kind = type(default[0]) if default else float
        if kind is int and not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            raise bad("a list of whole numbers")
        if kind is float and not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            raise bad("a list of numbers")
        return tuple(kind(v) for v in value)
    return value


@dataclass
class FieldConfig:
    """Everything that defines a trained field, stored in its checkpoint."""

    method: str = "fbnt"
    """Representation: 'fbnt' (FB-NTFields), 'ntfields' or 'pntfields' (one network over the map, configured by
    ``single``; build their configs with :func:`method_config`). Speed model, sampler and training loop are shared."""
    robot_radius: float = 0.2
    """Robot disc/sphere radius in metres; the speed model uses the clearance d_obs - robot_radius."""
    decomposition: DecompositionConfig = field(default_factory=DecompositionConfig)
    """Subdomain layout."""
    model: ModelConfig = field(default_factory=ModelConfig)
    """Network shape and time head."""
    speed: SpeedConfig = field(default_factory=SpeedConfig)
    """Target speed model."""
    train: TrainConfig = field(default_factory=TrainConfig)
    """Training loop."""
    single: SingleNetConfig = field(default_factory=SingleNetConfig)
    """The single network of ``ntfields`` / ``pntfields`` (unused by ``fbnt``)."""

    def validate(self, dim: Optional[int] = None) -> "FieldConfig":
        _check(self.method in METHODS, f"method '{self.method}': expected one of {', '.join(METHODS)}")
        _check(self.robot_radius >= 0 and math.isfinite(self.robot_radius),
               f"robot radius {self.robot_radius}: expected a distance >= 0 in metres")
        self.decomposition.validate(dim)
        self.model.validate()
        self.speed.validate()
        self.train.validate()
        self.single.validate()
        return self

    def to_dict(self) -> dict:
        """Plain nested dict (tuples become lists)."""
        def conv(v):
            if isinstance(v, dict):
                return {k: conv(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [conv(x) for x in v]
            return v
        return conv(asdict(self))

    @classmethod
    def from_dict(cls, data: dict) -> "FieldConfig":
        """Inverse of :meth:`to_dict`; unknown keys are an error."""
        def build(kls, d):
            if not isinstance(d, dict):
                raise InputError(f"config section for {kls.__name__}: expected a mapping")
            names = {f.name for f in fields(kls)}
            extra = set(d) - names
            if extra:
                raise InputError(f"{kls.__name__}: unknown settings {sorted(extra)}")
            defaults = {f.name: f.default for f in fields(kls)}
            return kls(**{k: _typed(kls.__name__, k, v, defaults[k]) for k, v in d.items()})

        data = dict(data)
        sub = {"decomposition": DecompositionConfig, "model": ModelConfig, "speed": SpeedConfig, "train": TrainConfig,
               "single": SingleNetConfig}
        kw = {k: build(kls, data.pop(k, {})) for k, kls in sub.items()}
        extra = set(data) - {"robot_radius", "method"}
        if extra:
            raise InputError(f"FieldConfig: unknown settings {sorted(extra)}")
        return cls(robot_radius=_typed("FieldConfig", "robot_radius", data.get("robot_radius", 0.2), 0.2),
                   method=_typed("FieldConfig", "method", data.get("method", "fbnt"), "fbnt"), **kw)


def method_config(method: str, parameters: Optional[int] = None) -> FieldConfig:
    """The default FieldConfig of ``method``, with ``parameters`` (target count) for the single-network ones.

    ``fbnt``: the defaults. ``ntfields``: raw coordinates, ELU, 4 encoder and 6 generator blocks, max/min
    operator, no progressive speed (NTFields trains against S* from the start), 69k parameters.
    ``pntfields``: 128 Fourier features (scale 0.5), Softplus, 2 and 3 blocks, smooth max/min, viscosity
    0.001 and the progressive speed, 74k parameters. Sampler, speed model, loss and the training aids are the
    defaults for every method, so a comparison isolates the representation.
    """
    cfg = FieldConfig(method=method)
    if method == "ntfields":
        cfg.single = SingleNetConfig(parameters=69_000)
        cfg.train.progressive_start = 1.0
    elif method == "pntfields":
        cfg.single = SingleNetConfig(parameters=74_000, encoder_blocks=2, generator_blocks=3,
                                     generator_input_layer=False, activation="softplus", symmetric="smooth",
                                     fourier_features=128, fourier_scale=0.5, viscosity=0.001)
    elif method != "fbnt":
        raise InputError(f"method '{method}': expected one of {', '.join(METHODS)}")
    if parameters is not None:
        if method == "fbnt":
            raise InputError("--parameters sets the size of ntfields/pntfields; size fbnt with --hidden")
        cfg.single.parameters = int(parameters)
        cfg.single.width = 0
    return cfg
