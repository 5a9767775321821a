"""Importing the package and OMPL exits cleanly (the ompl 1.7.0 wheel double-free fix), and the CLI starts."""

from __future__ import annotations

import subprocess
import sys

import pytest

from fbnt_ompl.core.maps.registry import SHIPPED


def _run(args, timeout=120):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("code", [
    "import fbnt_ompl",
    "from fbnt_ompl.ompl import ob, og",
    # a space and a setup built and torn down at exit: what the double free used to crash on
    "from fbnt_ompl.ompl import ob, og; s = og.SimpleSetup(ob.RealVectorStateSpace(2))",
])
def test_import_exits_zero(code):
    r = _run(["-c", code])
    assert r.returncode == 0, f"exit {r.returncode}\n{r.stderr[-2000:]}"


def test_exit_code_is_honest():
    """A non-zero exit code survives the interpreter shutdown after OMPL was imported."""
    r = _run(["-c", "import sys, fbnt_ompl.ompl; sys.exit(3)"])
    assert r.returncode == 3, r.stderr[-2000:]


def test_cli_maps_lists_shipped_maps():
    r = _run(["-m", "fbnt_ompl.cli", "maps"])
    assert r.returncode == 0, r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    names = {line.split()[0] for line in r.stdout.splitlines()[1:] if line.strip()}
    assert {"small_house", "room-32-32-4"} <= names
    assert names <= {m.name for m in SHIPPED}


def test_the_core_does_not_load_ompl():
    """World, maps, collision, validator, field training and report work without OMPL (and the CLI module
    itself imports nothing heavy, so Ctrl-C from its first moment is caught)."""
    code = ("import sys; import fbnt_ompl.cli.commands; heavy = [m for m in ('numpy', 'torch', 'ompl') if m in sys.modules]; "
            "assert not heavy, heavy; "
            "import fbnt_ompl.core.world, fbnt_ompl.core.maps, fbnt_ompl.core.collision, fbnt_ompl.core.validate, fbnt_ompl.core.geodesic, "
            "fbnt_ompl.core.queries, fbnt_ompl.train.trainer, fbnt_ompl.evaluate.report, fbnt_ompl.field.checkpoint; "
            "assert 'ompl' not in sys.modules")
    r = _run(["-c", code])
    assert r.returncode == 0, r.stderr[-2000:]
