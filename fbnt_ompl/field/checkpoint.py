"""One-file checkpoints of a trained field: weights, full config, decomposition, map fingerprint.

Saved atomically with :func:`fbnt_ompl.core.io.atomic_write`; loaded with ``torch.load(weights_only=True)``
(only tensors and plain containers, no code). Loading for a map whose fingerprint differs from the
one the field was trained on (or a different robot radius) is an :class:`InputError` unless
``force=True``. Truncated or foreign files are an :class:`InputError` too.

Planning needs no torch: :func:`read_checkpoint_np` gives the same contents with numpy arrays for tensors, from a
cache of numpy copies keyed by the file's SHA-256 (:func:`cache_dir`; written when a checkpoint is saved or first
read, loaded with ``np.load(allow_pickle=False)`` and JSON, so it holds no code either).
"""

from __future__ import annotations

import json
import logging
import os
import pickle
import warnings
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fbnt_ompl.core.errors import InputError
from fbnt_ompl.field.config import FieldConfig
from fbnt_ompl.field.train_config import migrate_train
from fbnt_ompl.core.io import CACHE_ENV, atomic_write, file_digest, prune_cache  # noqa: F401 (CACHE_ENV: named here too)
from fbnt_ompl.core.io import cache_dir as io_cache_dir
from fbnt_ompl.core.shipped import model_path, shipped_models

if TYPE_CHECKING:
    from fbnt_ompl.core.world import GridWorld
    from fbnt_ompl.field.fbnt import TimeField

log = logging.getLogger(__name__)

FORMAT = "fbnt_ompl.field"
"""Marker stored in every checkpoint."""
VERSION = 1
"""Checkpoint layout version."""
EARLIER_DEFAULTS = {"train": {"wall_normal": {"weight": 0.0}}}
"""Settings whose default changed after they were added: a checkpoint stores every setting its code knew, so a
stored config that lacks one predates the setting and was trained with the value here, not today's default."""
CACHE_KEEP = 64
"""Most numpy copies kept in the cache (the least recently written go first)."""


def save_field(path: str | os.PathLike, model: TimeField, world: GridWorld, extra: dict | None = None) -> None:
    """Write ``model`` trained on ``world`` to ``path`` (atomically); ``extra`` = plain JSON-like facts (report).
    Its numpy copy goes to the cache, so that planning with it starts without torch."""
    import torch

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
    _write_cached(file_digest(Path(path)), data)


def _checkpoint_file(path: str | os.PathLike) -> Path:
    """The checkpoint file ``path`` names (a path or a shipped map's name); InputError when there is none."""
    path = model_path(path)
    if not path.exists():
        shipped = shipped_models()
        hint = f" (nor a shipped model; shipped: {', '.join(shipped)})" if not Path(path).suffix and shipped else ""
        raise InputError(f"{path}: model file not found{hint}")
    if path.is_dir():
        raise InputError(f"{path}: is a folder, expected a model file from 'fbnt-ompl train'")
    return path


def read_checkpoint(path: str | os.PathLike) -> dict:
    """The raw checkpoint dict; InputError for a missing, truncated or foreign file. ``path`` may also be a shipped
    map's name (:func:`fbnt_ompl.core.shipped.model_path`)."""
    import torch

    path = _checkpoint_file(path)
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
    return _checked_contents(path, data)


def _checked_contents(path: Path, data) -> dict:
    """``data`` when it has a checkpoint's layout; else InputError naming ``path``."""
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


def read_checkpoint_np(path: str | os.PathLike) -> dict:
    """:func:`read_checkpoint`'s dict with numpy arrays for its tensors, without importing torch when the file's
    numpy copy is in the cache (else read with torch and the copy written). The same InputErrors."""
    path = _checkpoint_file(path)
    key = file_digest(path)  # a retrained checkpoint at the same path gets a new key
    data = _read_cached(key)
    if data is None:
        data = _numpy_form(read_checkpoint(path))
        _write_cached(key, data)
    return _checked_contents(path, data)


def cache_dir() -> Path | None:
    """The folder of the checkpoints' numpy copies: ``$FBNT_OMPL_CACHE``, else ``$XDG_CACHE_HOME/fbnt_ompl/fields``
    (``~/.cache/fbnt_ompl/fields``); None when ``FBNT_OMPL_CACHE`` is set empty (:func:`fbnt_ompl.core.io.cache_dir`)."""
    return io_cache_dir("fields")


def _numpy_form(data, arrays: list | None = None):
    """``data`` with every tensor as a numpy array (anything else as it is); with ``arrays`` the JSON skeleton
    instead, each tensor or array as ``{"__array__": i}`` and appended to ``arrays`` as an array (ValueError for what
    JSON cannot hold)."""
    if hasattr(data, "detach") and hasattr(data, "numpy"):  # a tensor (torch is loaded when there is one)
        data = data.detach().cpu().numpy()
    if isinstance(data, np.ndarray):
        if arrays is None:
            return data
        arrays.append(data)
        return {"__array__": len(arrays) - 1}
    if isinstance(data, dict):
        if arrays is not None and (not all(isinstance(k, str) for k in data) or "__array__" in data):
            raise ValueError("a mapping with keys JSON cannot hold")
        return {k: _numpy_form(v, arrays) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_numpy_form(v, arrays) for v in data]
    if arrays is None or data is None or isinstance(data, (str, bool, int, float)):
        return data
    raise ValueError(f"a {type(data).__name__} in the checkpoint")


def _from_skeleton(node, arrays: list):
    """Inverse of :func:`_numpy_form` with ``arrays``."""
    if isinstance(node, dict):
        if set(node) == {"__array__"}:
            return arrays[int(node["__array__"])]
        return {k: _from_skeleton(v, arrays) for k, v in node.items()}
    if isinstance(node, list):
        return [_from_skeleton(v, arrays) for v in node]
    return node


def _read_cached(key: str) -> dict | None:
    """The cached numpy copy of checkpoint ``key``, or None (no cache, no copy, or an unreadable one)."""
    folder = cache_dir()
    if folder is None or not (folder / f"{key}.npz").is_file():
        return None
    try:
        with np.load(folder / f"{key}.npz", allow_pickle=False) as z:
            arrays = [z[f"a{i}"] for i in range(int(z["count"]))]
            return _from_skeleton(json.loads(str(z["skeleton"])), arrays)
    except (OSError, ValueError, KeyError, IndexError, TypeError, zipfile.BadZipFile) as exc:
        log.debug("checkpoint cache %s unreadable (%s): reading the checkpoint", key[:12], exc)
        return None


def _write_cached(key: str, data: dict) -> None:
    """Write the numpy copy of ``data`` (tensors or their arrays) as checkpoint ``key`` (atomically); a cache that
    cannot be written is skipped (planning then reads the checkpoint with torch)."""
    folder = cache_dir()
    if folder is None:
        return
    arrays: list = []
    try:
        skeleton = json.dumps(_numpy_form(data, arrays))
        folder.mkdir(parents=True, exist_ok=True)
        with atomic_write(folder / f"{key}.npz", "wb") as fh:
            np.savez(fh, skeleton=np.array(skeleton), count=np.array(len(arrays)),
                     **{f"a{i}": a for i, a in enumerate(arrays)})
        prune_cache(folder, "*.npz", CACHE_KEEP)
    except (OSError, ValueError, TypeError, InputError) as exc:
        log.debug("checkpoint cache not written (%s)", exc)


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


def check_stored(path, data: dict, world: GridWorld | None = None, robot_radius: float | None = None,
                 force: bool = False, method: str | None = None) -> None:
    """InputError unless checkpoint ``data`` (read from ``path``) holds a field of ``method`` trained for ``world``
    and ``robot_radius`` (each checked when given; with ``force`` another map or radius is only a warning)."""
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


def load_field(path: str | os.PathLike, world: GridWorld | None = None, robot_radius: float | None = None,
               force: bool = False, device: str = "cpu", method: str | None = None) -> TimeField:
    """Load a field; with ``world`` (and ``robot_radius``) check it was trained for them unless ``force``.

    With ``method`` (``fbnt``, ``ntfields``, ``pntfields``) a field of another representation is an
    :class:`InputError` (``force`` does not change that: the planners differ).

    The returned model has ``.meta`` (the stored map facts and extras) and is in eval mode.
    """
    data = read_checkpoint(path)
    check_stored(path, data, world, robot_radius, force, method)
    return _field(path, data, device)


def load_inference_field(path: str | os.PathLike, world: GridWorld | None = None, robot_radius: float | None = None,
                         force: bool = False, method: str | None = None):
    """A checkpoint's field for planning: a :class:`~fbnt_ompl.field.frozen.FrozenField` for an fbnt field (no torch
    when the file's numpy copy is cached), the torch module of the other representations. The checks and InputErrors
    of :func:`load_field`."""
    data = read_checkpoint_np(path)
    check_stored(path, data, world, robot_radius, force, method)
    return _field(path, data)


def _field(path, data: dict, device: str | None = None):
    """The field that checked checkpoint contents ``data`` (read from ``path``) hold, with ``.meta``: with ``device``
    the torch module on it, in eval mode (its weights from tensors or their arrays); without, a
    :class:`~fbnt_ompl.field.frozen.FrozenField` for an fbnt field and the torch module on the CPU for the others."""
    from fbnt_ompl.field.decomposition import Decomposition

    try:
        cfg = stored_config(data["config"])
        dec = Decomposition.from_dict(data["decomposition"])
        meta = {"map": dict(data["map"]), "extra": data.get("extra", {})}
        if device is None and cfg.method == "fbnt":
            from fbnt_ompl.field.frozen import FrozenField

            return FrozenField(dec, cfg, data["state_dict"], meta)
        import torch

        from fbnt_ompl.field.methods import field_class

        model = field_class(cfg.method)(dec, cfg)
        model.load_state_dict({k: torch.as_tensor(v) for k, v in data["state_dict"].items()})
    except (KeyError, TypeError, ValueError, RuntimeError, AttributeError, IndexError) as exc:
        raise InputError(f"{path}: inconsistent checkpoint ({str(exc).splitlines()[0][:160]})") from None
    model.meta = meta
    return model.to(device or "cpu").eval()
