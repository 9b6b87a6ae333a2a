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

echo "== 4. render 2 views per scene (RealSense 640x480, 20000 points, depth noise) into Zarr shards =="
$BIN/datagen render --dataset "$DATA/demo/col" --views-per-scene 2 --depth-noise \
  --out "$DATA/demo/col-views.zarr" --workers "$WORKERS"
$BIN/datagen validate "$DATA/demo/col-views.zarr"
$BIN/datagen show-view "$DATA/demo/col-views.zarr" 0 --out "$DATA/demo/col_view0.png"
echo "pictures: $DATA/demo/grasps_$first.png $DATA/demo/col_scene0.png $DATA/demo/col_view0.png"
