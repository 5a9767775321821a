#!/usr/bin/env bash
# Create ./.venv (once) and install fbnt_ompl into it with the test and Ray extras (the sweep's tests run on local
# Ray), CPU-only torch pinned by constraints.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PY" -m venv .venv
fi
if ! .venv/bin/python -c "import fbnt_ompl, pytest, ray, tcod" >/dev/null 2>&1; then
    .venv/bin/python -m pip install -q --upgrade pip >/dev/null 2>&1 || true
    .venv/bin/python -m pip install -q -c constraints.txt -e ".[test,ray]"
fi
