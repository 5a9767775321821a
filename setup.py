"""Build hook: a wheel carries the shipped maps and checkpoints as package data (``fbnt_ompl/_data``).

Everything else is in ``pyproject.toml``. Editable installs skip the copy: they read the checkout's
``maps/`` and ``models/`` directly (``fbnt_ompl/core/shipped.py``).
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
SHIPPED = {"maps": ("*.yaml", "*.pgm", "*.png", "*.map", "*.scen", "*.md", "*.stl", "*.obj"),
           "models": ("*.pt", "*.train.txt")}


class BuildWithData(build_py):
    """``build_py`` that also copies ``maps/`` and ``models/`` into ``fbnt_ompl/_data/``."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        for kind, patterns in SHIPPED.items():
            src = ROOT / kind
            if not src.is_dir():
                continue
            for pattern in patterns:
                for f in src.rglob(pattern):
                    dest = Path(self.build_lib) / "fbnt_ompl" / "_data" / kind / f.relative_to(src)
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copy2(f, dest)


setup(cmdclass={"build_py": BuildWithData})
