"""One-file checkpoints of a trained field: weights, full config, decomposition, map fingerprint.

Saved atomically with :func:`fbnt_ompl.core.io.atomic_write`; loaded with ``torch.load(weights_only=True)``
(only tensors and plain containers, no code). Loading for a map whose fingerprint differs from the
one the field was trained on (or a different robot radius) is an :class:`InputError` unless
``force=True``. Truncated or foreign files are an :class:`InputError` too.
"""

from __future__ import annotations

import logging
import os
import pickle
import warnings
import zipfile
from pathlib import Path

import torch

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.field.train_config import migrate_train
from fbnt_ompl.field.decomposition import Decomposition
from fbnt_ompl.field.fbnt import TimeField
from fbnt_ompl.field.methods import field_class
from fbnt_ompl.core.io import atomic_write
from fbnt_ompl.core.shipped import model_path, shipped_models
from fbnt_ompl.core.world import GridWorld

log = logging.getLogger(__name__)

FORMAT = "fbnt_ompl.field"
"""Marker stored in every checkpoint."""
VERSION = 1
"""Checkpoint layout version."""
EARLIER_DEFAULTS = {"train": {"wall_normal": {"weight": 0.0}}}
"""Settings whose default changed after they were added: a checkpoint stores every setting its code knew, so a
stored config that lacks one predates the setting and was trained with the value here, not today's default."""


def save_field(path: str | os.PathLike, model: TimeField, world: GridWorld, extra: dict | None = None) -> None:
    """Write ``model`` trained on ``world`` to ``path`` (atomically); ``extra`` = plain JSON-like facts (report)."""
    data = {
        "format": FORMAT,
        "version": VERSION,
        "method": model.cfg.method,
        "config": model.cfg.to_dict(),
        "decomposition": model.dec.to_dict(),
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "map": {"name": world.name, "fingerprint": world.fingerprint(), "dim": world.dim,
                "robot_radius": float(model.cfg.robot_radius)},
        "extra": extra or {},
    }
    with atomic_write(path, "wb") as fh:
        torch.save(data, fh)


def read_checkpoint(path: str | os.PathLike) -> dict:
    """The raw checkpoint dict; InputError for a missing, truncated or foreign file. ``path`` may also be a shipped
    map's name (:func:`fbnt_ompl.core.shipped.model_path`)."""
    path = model_path(path)
    if not path.exists():
        shipped = shipped_models()
        hint = f" (nor a shipped model; shipped: {', '.join(shipped)})" if not Path(path).suffix and shipped else ""
        raise InputError(f"{path}: model file not found{hint}")
    if path.is_dir():
        raise InputError(f"{path}: is a folder, expected a model file from 'fbnt-ompl train'")
    try:
        with warnings.catch_warnings():  # torch warns about the file's contents before it refuses them
            warnings.simplefilter("ignore")
            data = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:  # weights_only refused an object: code or a foreign class
        raise InputError(f"{path}: not a fbnt_ompl checkpoint (or an unsafe one: it holds objects other than "
                         "tensors and plain containers)") from None
    except (RuntimeError, EOFError, zipfile.BadZipFile, ValueError, OSError, AttributeError, TypeError,
            KeyError, IndexError, UnicodeDecodeError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"{path}: not a fbnt_ompl checkpoint (truncated or foreign file: {msg[:120]})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise InputError(f"{path}: not a fbnt_ompl checkpoint")
    if data.get("version") != VERSION:
        raise InputError(f"{path}: checkpoint version {data.get('version')}, this code reads version {VERSION}")
    for key in ("config", "decomposition", "state_dict", "map"):
        if key not in data:
            raise InputError(f"{path}: checkpoint lacks '{key}'")
        if not isinstance(data[key], dict):
            raise InputError(f"{path}: checkpoint entry '{key}' is a {type(data[key]).__name__}, expected a mapping")
    if not isinstance(data.get("extra", {}), dict):
        raise InputError(f"{path}: checkpoint entry 'extra' is a {type(data['extra']).__name__}, expected a mapping")
    return data


def stored_config(config: dict) -> FieldConfig:
    """The FieldConfig a checkpoint stores, the settings it predates (:data:`EARLIER_DEFAULTS`) at their earlier
    values."""
    def fill(stored, earlier):
        if not isinstance(stored, dict):
            return stored
        out = dict(stored)
        for k, v in earlier.items():
            out[k] = fill(out.get(k, {}), v) if isinstance(v, dict) else out.get(k, v)
        return out

    out = {k: migrate_train(k, v, "checkpoint") if isinstance(v, dict) else v for k, v in config.items()}
    return FieldConfig.from_dict(fill(out, EARLIER_DEFAULTS), where="checkpoint")


def load_field(path: str | os.PathLike, world: GridWorld | None = None, robot_radius: float | None = None,
               force: bool = False, device: str = "cpu", method: str | None = None) -> TimeField:
    """Load a field; with ``world`` (and ``robot_radius``) check it was trained for them unless ``force``.

    With ``method`` (``fbnt``, ``ntfields``, ``pntfields``) a field of another representation is an
    :class:`InputError` (``force`` does not change that: the planners differ).

    The returned model has ``.meta`` (the stored map facts and extras) and is in eval mode.
    """
    data = read_checkpoint(path)
    m = data["map"]
    stored = (data["config"].get("method") or "fbnt") if isinstance(data["config"], dict) else "fbnt"
    if method is not None and stored != method:
        raise InputError(f"{path}: a {stored} field; the {method} planner needs one trained with "
                         f"'fbnt-ompl train --method {method}'")
    if world is not None:
        if world.fingerprint() != m.get("fingerprint"):
            msg = (f"{path}: trained on map '{m.get('name')}' (fingerprint {str(m.get('fingerprint'))[:12]}), "
                   f"not on '{world.name}' ({world.fingerprint()[:12]})")
            if not force:
                raise InputError(msg + "; use it anyway with --force (force=True in Python)")
            log.warning(msg)
    try:
        trained_radius = float(m.get("robot_radius", -1))
    except (TypeError, ValueError):
        raise InputError(f"{path}: checkpoint's robot radius {m.get('robot_radius')!r} is not a number") from None
    if robot_radius is not None and abs(float(robot_radius) - trained_radius) > 1e-9:
        msg = f"{path}: trained for robot radius {m.get('robot_radius')} m, not {robot_radius} m"
        if not force:
            raise InputError(msg + "; use it anyway with --force (force=True in Python)")
        log.warning(msg)
    try:
        cfg = stored_config(data["config"])
        dec = Decomposition.from_dict(data["decomposition"])
        model = field_class(cfg.method)(dec, cfg)
        model.load_state_dict(data["state_dict"])
    except (KeyError, TypeError, ValueError, RuntimeError, AttributeError, IndexError) as exc:
        raise InputError(f"{path}: inconsistent checkpoint ({str(exc).splitlines()[0][:160]})") from None
    model.meta = {"map": dict(m), "extra": data.get("extra", {})}
    return model.to(device).eval()
