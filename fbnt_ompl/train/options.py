"""The training options a user sets by name: ``fbnt-ompl train``'s flags and a sweep's named training configs.

:class:`TrainOptions` is declared once; the command line fills it from its flags, a sweep spec from the keys of a
config entry (the same names), and :meth:`TrainOptions.resolve` makes the validated
:class:`~fbnt_ompl.field.config.FieldConfig` either way.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Optional

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.config import METHODS, FieldConfig, method_config


def parse_subdomains(text: str) -> tuple[int, ...]:
    """``'8x5'`` -> ``(8, 5)``; ``'6'`` -> ``(6,)`` (expanded to every axis later)."""
    if not re.fullmatch(r"\s*\d+(\s*[xX]\s*\d+)*\s*", text or ""):
        raise InputError(f"--subdomains '{text}': expected counts per axis like 8x5")
    vals = tuple(int(v) for v in re.split(r"[xX]", text))
    if any(v < 1 for v in vals):
        raise InputError(f"--subdomains '{text}': expected at least one subdomain per axis")
    return vals


def read_field_config(path: str) -> FieldConfig:
    """A FieldConfig from a YAML file (``yaml.safe_load``), with a clear error naming the file."""
    from fbnt_ompl.core.io import read_yaml

    data = read_yaml(path, "config file", "a FieldConfig YAML file")
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping of FieldConfig sections (decomposition, model, speed, train)")
    try:
        return FieldConfig.from_dict(data)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{path}: {exc}") from None


@dataclass
class TrainOptions:
    """One training's options; unset ones keep the defaults of the method's FieldConfig (errors name the flag).

    Each field is declared here once: ``fbnt-ompl train`` makes its flag from it (``--`` and the name with
    dashes; ``type``, ``range``, ``choices``, ``metavar`` and ``help`` from the metadata; text without a ``type``) and a sweep's training
    config takes the same names as keys."""

    method: Optional[str] = field(default=None, metadata={
        "choices": METHODS, "help": "representation: fbnt (FB-NTFields, the default), ntfields or pntfields (one "
        "network over the map; same speed model, sampler, training loop, descent and validator)"})
    """``fbnt`` (default), ``ntfields`` or ``pntfields`` (``--method``)."""
    parameters: Optional[int] = field(default=None, metadata={
        "range": (100, 10**9), "help": "ntfields/pntfields: target parameter count (default 69000 / 74000)"})
    """Target parameter count of ntfields/pntfields (``--parameters``)."""
    time_budget: Optional[float] = field(default=None, metadata={
        "type": float, "metavar": "SECONDS",
        "help": "train for this many CPU seconds instead of a number of epochs (schedules follow the time)"})
    """CPU seconds of training instead of a number of epochs (``--time-budget``)."""
    epochs: Optional[int] = field(default=None, metadata={
        "range": (0, 10**6), "help": "training epochs (default from the config)"})
    """Training epochs (``--epochs``)."""
    subdomains: Optional[str] = field(default=None, metadata={
        "metavar": "NxM", "help": "subdomains per axis, e.g. 8x5 (default: from a 3 m target width)"})
    """Subdomains per axis such as ``8x5`` (``--subdomains``)."""
    hidden: Optional[str] = field(default=None, metadata={
        "metavar": "W,W",
        "help": "hidden sine-layer widths of each subdomain's SIREN, e.g. 32,32 (default 20,20; fbnt only)"})
    """Hidden widths of each subdomain's SIREN such as ``32,32`` (``--hidden``)."""
    workers: Optional[int] = field(default=None, metadata={
        "range": (1, 4096), "help": "train data-parallel on this many workers, this process and N - 1 Ray actors of "
        "one CPU each (default 1: no Ray; --address joins a cluster)"})
    """Data-parallel workers (``--workers``; :mod:`fbnt_ompl.train.parallel`); not part of the FieldConfig."""
    config: Optional[str] = field(default=None, metadata={
        "metavar": "FIELD.yaml", "help": "a FieldConfig in YAML (the checkpoint's 'config' form); flags above override it"})
    """A FieldConfig YAML file (``--config``); the options above override it."""

    def resolve(self, dim: int, robot_radius: float, seed: int) -> FieldConfig:
        """The validated FieldConfig of these options for a ``dim``-D map, robot radius (m) and seed."""
        if self.workers is not None and not 1 <= self.workers <= 4096:
            raise InputError(f"workers {self.workers}: expected 1 to 4096 workers")
        method = self.method
        if self.config:
            cfg = read_field_config(self.config)
            if method is not None and method != cfg.method:
                raise InputError(f"--method {method}: the config file {self.config} is for method '{cfg.method}'")
            if self.parameters is not None:
                cfg.single.parameters, cfg.single.width = int(self.parameters), 0
        else:
            cfg = method_config(method or "fbnt", self.parameters)
        cfg.robot_radius = float(robot_radius)
        budget = self.time_budget
        if budget is not None:
            if not (budget > 0 and budget < 1e7):
                raise InputError(f"--time-budget {budget}: expected a positive number of seconds")
            cfg.train.time_budget_s = float(budget)
        if self.hidden:
            if cfg.method != "fbnt":
                raise InputError(f"--hidden sizes the subdomain networks of fbnt; size {cfg.method} with --parameters")
            try:
                cfg.model.hidden = tuple(int(v) for v in self.hidden.split(","))
                if any(not 1 <= w <= 4096 for w in cfg.model.hidden):
                    raise ValueError
            except ValueError:
                raise InputError(f"--hidden '{self.hidden}': expected comma-separated widths like 32,32") from None
        if self.subdomains:
            sub = parse_subdomains(self.subdomains)
            cfg.decomposition.subdomains = sub * dim if len(sub) == 1 else sub
        if self.epochs is not None:
            cfg.train.epochs = int(self.epochs)
        cfg.train.seed = cfg.model.seed = int(seed)
        return cfg.validate(dim)
