#!/usr/bin/env bash
# The test suite: set up .venv if needed, then run pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup_venv.sh
exec .venv/bin/python -m pytest -q "$@"
