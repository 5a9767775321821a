#!/usr/bin/env bash
# The main job: set up .venv if needed, then run the demo on the shipped small house map.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup_venv.sh
exec .venv/bin/fbnt-ompl demo "$@"
