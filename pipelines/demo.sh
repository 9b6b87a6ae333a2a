#!/usr/bin/env bash
# The embedded end-to-end run: the longest pipeline that works today.
# Usage: pipelines/demo.sh DATA_DIR WORKERS
set -euo pipefail
DATA=${1:-data}; WORKERS=${2:-2}
BIN=.venv/bin
bash pipelines/dataset.sh col "$DATA" "$WORKERS" 32
first=$(ls "$DATA/demo/grasps"/*.h5 | head -1 | xargs -n1 basename | sed 's/\.h5$//')
$BIN/datagen show-grasps "$DATA/demo/grasps" "$first" --out "$DATA/demo/grasps_$first.png"
$BIN/datagen inspect "$DATA/demo/col"
echo "pictures: $DATA/demo/grasps_$first.png $DATA/demo/col_scene0.png"
