#!/usr/bin/env bash
# Reproduce the shipped checkpoints in models/ with the project's own train command (default settings).
# Two maps train at a time (each uses one torch thread). Usage: scripts/train_models.sh [MAP ...]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup_venv.sh
maps=("$@")
[ ${#maps[@]} -gt 0 ] || maps=(small_house willow_garage auburn depot aloha cabin)
mkdir -p models
for m in "${maps[@]}"; do
    sem=$(jobs -rp | wc -l)
    while [ "$sem" -ge 2 ]; do sleep 2; sem=$(jobs -rp | wc -l); done
    echo "fbnt-ompl train $m -o models/$m.pt"
    .venv/bin/fbnt-ompl train "$m" -o "models/$m.pt" --no-progress > "models/$m.train.txt" 2>&1 &
done
wait
