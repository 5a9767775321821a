#!/usr/bin/env bash
# Reproduce the shipped checkpoints in models/ with the project's own train command: default settings,
# plus configs/<map>.yaml where one exists. JOBS maps train at a time (default 2; each uses one torch thread).
# Usage: [JOBS=N] scripts/train_models.sh [MAP ...]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup_venv.sh
maps=("$@")
[ ${#maps[@]} -gt 0 ] || maps=(willow_garage building_31 atkinson_1f small_house depot smoothers_world aloha cabin foyil dalcour hercules badger kerrtown
                              chireno calavo auburn)
jobs_max=${JOBS:-2}
mkdir -p models
for m in "${maps[@]}"; do
    while [ "$(jobs -rp | wc -l)" -ge "$jobs_max" ]; do sleep 2; done
    extra=()
    [ -f "configs/$m.yaml" ] && extra=(--config "configs/$m.yaml")
    echo "fbnt-ompl train $m -o models/$m.pt ${extra[*]}"
    .venv/bin/fbnt-ompl train "$m" -o "models/$m.pt" "${extra[@]}" --no-progress > "models/$m.train.txt" 2>&1 &
done
wait
