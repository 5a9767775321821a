"""Typed configuration of an FB-NTFields time field: decomposition, network, speed model, training.

Every value is checked by ``validate()``; bad values raise :class:`~fbnt_ompl.core.errors.InputError`
with a one-line message naming the field. ``FieldConfig.to_dict``/``from_dict`` give a plain dict
(JSON- and ``torch.load(weights_only=True)``-safe) for checkpoints.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from typing import Optional

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.core.robot import ROBOT_RADIUS
from fbnt_ompl.field.train_config import TrainConfig, migrate_train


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
    """Standard deviation of the frequencies c (cycles per normalised subdomain width); the sine layers make higher
    frequencies from them."""
    hidden: tuple[int, ...] = (20, 20)
    """Widths of the sine layers of each subdomain SIREN."""
    embedding: int = 32
    """Dimension k of the latent embedding Phi(q) (output of a linear last layer). T is a smooth L-infinity
    distance between embeddings: a geodesic metric with many walls needs many coordinates to be embedded without
    leaks."""
    omega: float = 1.0
    """Sine frequency factor omega in sin(omega (W x + b)) of the hidden layers."""
    alpha: float = 3.0
    """Scale alpha of the LogSumExp time generator in metres of free-space travel (T is reported in these units).
    The smooth max averages the k dims while beta |Delta_j| << 1 and picks the largest when beta |Delta_j| >> log k."""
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
    s_const: float = 1.0
    """TSDF scale; with 1 the free-space speed is 1 m per time unit (S* maximal at TSDF = 1)."""

    def validate(self) -> "SpeedConfig":
        _check(self.d_min > 0, f"d_min {self.d_min}: expected a positive distance in metres")
        _check(self.d_max > self.d_min, f"d_max {self.d_max}: expected a distance above d_min={self.d_min}")
        _check(0 < self.s_const <= 2, f"s_const {self.s_const}: expected in (0, 2] (TSDF above 2 reverses the speed)")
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
    robot_radius: float = ROBOT_RADIUS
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
    def from_dict(cls, data: dict, where: str = "config") -> "FieldConfig":
        """Inverse of :meth:`to_dict`; unknown keys are an error. Settings of earlier versions are read by
        :func:`~fbnt_ompl.field.train_config.migrate_train` (``where`` names the source in its errors)."""
        def build(kls, d, section):
            if not isinstance(d, dict):
                raise InputError(f"config section {section}: expected a mapping")
            known = {f.name: f for f in fields(kls)}
            extra = set(d) - set(known)
            if extra:
                raise InputError(f"{kls.__name__}: unknown settings {sorted(extra)}")
            kw = {}
            for k, v in d.items():
                f = known[k]
                if is_dataclass(f.default_factory):  # a nested section (a loss term's settings)
                    kw[k] = build(f.default_factory, v, f"{section}.{k}")
                else:
                    kw[k] = _typed(kls.__name__, k, v, f.default)
            return kls(**kw)

        data = dict(data)
        sub = {"decomposition": DecompositionConfig, "model": ModelConfig, "speed": SpeedConfig, "train": TrainConfig,
               "single": SingleNetConfig}
        kw = {}
        for k, kls in sub.items():
            d = data.pop(k, {})
            kw[k] = build(kls, migrate_train(k, d, where) if isinstance(d, dict) else d, k)
        extra = set(data) - {"robot_radius", "method"}
        if extra:
            raise InputError(f"FieldConfig: unknown settings {sorted(extra)}")
        return cls(robot_radius=_typed("FieldConfig", "robot_radius", data.get("robot_radius", ROBOT_RADIUS),
                                     ROBOT_RADIUS),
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
