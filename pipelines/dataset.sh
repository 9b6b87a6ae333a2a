#!/usr/bin/env bash
# Stage 3: cluttered scenes from the embedded library (ACRONYM-FORK01 or -COL), with a picture.
# Usage: pipelines/dataset.sh VARIANT DATA_DIR WORKERS [SCENES]
set -euo pipefail
VARIANT=${1:?fork01 or col}; DATA=${2:-data}; WORKERS=${3:-2}; SCENES=${4:-32}
BIN=.venv/bin
bash pipelines/embedded_grasps.sh "$DATA" "$WORKERS"
echo "== 3. $SCENES cluttered scenes, variant $VARIANT =="
$BIN/datagen scenes --variant "$VARIANT" --scenes "$SCENES" --library "$DATA/demo/library" \
  --grasps "$DATA/demo/grasps" --out "$DATA/demo/$VARIANT" --workers "$WORKERS"
$BIN/datagen validate "$DATA/demo/$VARIANT"
$BIN/datagen show-scene "$DATA/demo/$VARIANT" 0 --out "$DATA/demo/${VARIANT}_scene0.png"
