"""Machine and commit facts printed by every benchmark script."""

from __future__ import annotations

import os
import platform
import subprocess


def machine_line() -> str:
    """One line: CPU model, core count, Python, torch, commit."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    commit = ""
    for where in (os.path.dirname(__file__), os.getcwd()):  # the checkout the package runs from, else the caller's
        try:
            commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                    cwd=where).stdout.strip()
        except OSError:
            pass
        if commit:
            break
    commit = commit or "?"
    try:
        import torch

        tv = torch.__version__
    except ImportError:
        tv = "-"
    return f"machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, torch {tv}, commit {commit}"
