#!/usr/bin/env bash
# Reproduce the shipped checkpoints in models/: the sweep spec sweeps/models.yaml (FB-NTFields' default training,
# seed 0, every shipped map) on local Ray, one task per core; finished maps are skipped on a rerun.
# Usage: scripts/train_models.sh [--maps A,B] [--jobs N] [--address RAY_ADDRESS]   (options of 'fbnt-ompl sweep')
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup_venv.sh
exec .venv/bin/fbnt-ompl sweep sweeps/models.yaml "$@"
