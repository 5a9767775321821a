"""Where the shipped maps and checkpoints are: a data directory, the installed package data, or the checkout.

A wheel carries the repository's ``maps/`` and ``models/`` as package data under ``fbnt_ompl/_data/``
(copied there by ``setup.py`` at build time); an editable install and the source checkout use the
repository's folders. ``FBNT_OMPL_DATA`` (a folder with ``maps/`` and ``models/``) overrides both, and
``FBNT_MAPS_DIR`` the maps alone.
"""

from __future__ import annotations

import os
from pathlib import Path

KINDS = ("maps", "models")
"""The shipped data folders."""

_PACKAGE = Path(__file__).resolve().parent.parent  # fbnt_ompl/


def data_dir(kind: str) -> Path:
    """The folder of the shipped ``kind`` (``"maps"`` or ``"models"``), first of: ``$FBNT_MAPS_DIR`` (maps),
    ``$FBNT_OMPL_DATA/<kind>``, the package data ``fbnt_ompl/_data/<kind>`` (wheel install), the checkout's
    ``<kind>/`` next to the package. The last candidate is returned when none exists (it lists nothing)."""
    if kind not in KINDS:
        raise ValueError(f"data kind {kind!r}: expected one of {', '.join(KINDS)}")
    if kind == "maps" and os.environ.get("FBNT_MAPS_DIR"):
        return Path(os.environ["FBNT_MAPS_DIR"])
    if os.environ.get("FBNT_OMPL_DATA"):
        return Path(os.environ["FBNT_OMPL_DATA"]) / kind
    for candidate in (_PACKAGE / "_data" / kind, _PACKAGE.parent / kind):
        if candidate.is_dir():
            return candidate
    return _PACKAGE.parent / kind


def checkout_root() -> Path | None:
    """The repository checkout the package runs from (the folder with its ``pyproject.toml``), or None for an
    installed wheel."""
    root = _PACKAGE.parent
    return root if (root / "pyproject.toml").is_file() else None


def portable_path(path: str | os.PathLike) -> str:
    """``path`` as a result file names it: relative to the repository root when it lies in the checkout the package
    runs from (so committed results name no machine's folders), else absolute."""
    p = Path(path).absolute()
    root = checkout_root()
    if root is not None:
        try:
            return p.relative_to(root.absolute()).as_posix()
        except ValueError:
            pass
    return str(p)


def shipped_models() -> list[str]:
    """Names of the maps that have a shipped checkpoint (``models/NAME.pt``)."""
    folder = data_dir("models")
    return sorted(p.stem for p in folder.glob("*.pt")) if folder.is_dir() else []


def model_path(model: str | os.PathLike) -> Path:
    """The checkpoint file ``model`` names: a file path as it is, or a shipped map's name (``"small_house"``, no
    folder and no suffix) as its shipped checkpoint, which works after ``pip install`` too. A name that is neither
    an existing file nor a shipped model is returned as a path (the loader reports it missing)."""
    path = Path(model)
    if not path.exists() and not path.suffix and len(path.parts) == 1:
        candidate = data_dir("models") / f"{path.name}.pt"
        if candidate.is_file():
            return candidate
    return path
