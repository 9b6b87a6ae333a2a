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
echo "== 5. the embedded benchmark: novel-object scenes, GraspNet-1Billion AP of the ground-truth oracle =="
$BIN/datagen scenes --variant fork01 --split novel --scenes 8 --library "$DATA/demo/library" \
  --grasps "$DATA/demo/grasps" --out "$DATA/demo/novel" --workers "$WORKERS"
$BIN/datagen render --dataset "$DATA/demo/novel" --views-per-scene 2 --out "$DATA/demo/novel-views.zarr" --workers "$WORKERS"
$BIN/evaluation oracle --data "$DATA/demo/novel-views.zarr" --out "$DATA/demo/predictions/oracle"
$BIN/evaluation ap --split novel --data "$DATA/demo/novel-views.zarr" --predictions "$DATA/demo/predictions/oracle" \
  --out "$DATA/demo/reports/ap-oracle" --workers "$WORKERS"
echo "pictures: $DATA/demo/grasps_$first.png $DATA/demo/col_scene0.png $DATA/demo/col_view0.png"
