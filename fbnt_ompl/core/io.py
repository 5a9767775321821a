"""Small file helpers: atomic writes and JSON of numpy data."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from fbnt_ompl.core.errors import InputError


def default_file_mode() -> int:
    """The permissions a plain ``open`` gives a new file: 0666 less the process's umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _probe(folder: Path, what: str, path: Path) -> None:
    """Raise InputError unless a file can be created in ``folder``, or in the nearest folder above it that
    exists (where the missing ones would be made); leaves nothing behind."""
    probe_dir = folder
    while not probe_dir.exists() and probe_dir != probe_dir.parent:
        probe_dir = probe_dir.parent
    if not probe_dir.is_dir():
        raise InputError(f"{what} {path}: {probe_dir} is a file, not a folder")
    try:
        fd, probe = tempfile.mkstemp(dir=probe_dir, prefix=".fbnt_ompl.", suffix=".probe")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"{what} {path}: cannot write there ({exc.strerror or exc})") from None


def check_output_file(path: str | os.PathLike, what: str = "output") -> Path:
    """Raise :class:`InputError` unless a file can be written at ``path`` (checked before long work).

    Nothing is created: a probe file in the nearest existing folder finds a read-only place, ``/proc``,
    a folder at ``path`` or a file where a folder should be.
    """
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{what} {path}: is a folder, expected a file path")
    _probe(path.parent, what, path)
    return path


def check_output_dir(path: str | os.PathLike, what: str = "output folder") -> Path:
    """Raise :class:`InputError` unless ``path`` is, or can be made, a folder that files can be written to."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{what} {path}: exists and is not a folder")
    _probe(path, what, path)
    return path


CACHE_ENV = "FBNT_OMPL_CACHE"
"""Environment variable of the cache folder: the checkpoints' numpy copies in it, other kinds in its subfolders;
set empty, no cache."""


def cache_dir(kind: str = "fields") -> Path | None:
    """The cache folder of ``kind`` ('fields': the checkpoints' numpy copies, 'grids': large distance grids):
    ``$FBNT_OMPL_CACHE`` (fields) or its subfolder ``kind``, else ``$XDG_CACHE_HOME/fbnt_ompl/KIND``
    (``~/.cache/fbnt_ompl/KIND``); None when ``FBNT_OMPL_CACHE`` is set empty."""
    env = os.environ.get(CACHE_ENV)
    if env is not None:
        if not env:
            return None
        return Path(env) if kind == "fields" else Path(env) / kind
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "fbnt_ompl" / kind


def prune_cache(folder: Path, pattern: str, keep: int) -> None:
    """Delete all but the ``keep`` most recently written files of ``folder`` that match ``pattern``."""
    for stale in sorted(folder.glob(pattern), key=lambda p: p.stat().st_mtime)[:-keep]:
        stale.unlink(missing_ok=True)


def file_digest(path: str | os.PathLike) -> str:
    """SHA-256 of a file's bytes, hex (read in 1 MiB blocks)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w") -> Iterator[Any]:
    """Open a temporary file beside ``path`` and move it over ``path`` only if the block succeeds.

    The file gets the permissions a plain ``open`` would give it (0666 less the umask).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, default_file_mode())
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def write_json(path: str | os.PathLike, data: Any) -> None:
    """Write JSON atomically (numpy arrays become lists)."""
    with atomic_write(path, "w") as fh:
        json.dump(data, fh, indent=1, default=_default)
        fh.write("\n")


def read_yaml(path: str | os.PathLike, what: str, expected: str) -> Any:
    """The content of a YAML file (``yaml.safe_load``); :class:`InputError` naming the file for one that is missing,
    a folder, binary or malformed (``what``: ``config file``; ``expected``: ``a FieldConfig YAML file``)."""
    import yaml

    try:
        with open(path) as fh:
            return yaml.safe_load(fh)
    except FileNotFoundError:
        raise InputError(f"{path}: {what} not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, expected {expected}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file, expected {expected}") from None
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: malformed YAML ({str(exc).splitlines()[0]})") from None
