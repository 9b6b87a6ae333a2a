#!/usr/bin/env bash
# The embedded end-to-end run: the longest pipeline that works today.
# Usage: pipelines/demo.sh DATA_DIR WORKERS
set -euo pipefail
DATA=${1:-data}; WORKERS=${2:-2}
BIN=.venv/bin
echo "== 1. object library from pybullet_data (a subset of each split for the demo) =="
$BIN/datagen objects --source pybullet --limit 20 --out "$DATA/demo/library" --workers "$WORKERS"
$BIN/datagen validate "$DATA/demo/library"

echo "== 2. object grasps: antipodal sampling + pybullet shake labels (ACRONYM .h5), a few objects =="
$BIN/datagen grasps --library "$DATA/demo/library" --grasps-per-object 64 --limit 6 --out "$DATA/demo/grasps" --workers "$WORKERS"
first=$(ls "$DATA/demo/grasps"/*.h5 | head -1 | xargs -n1 basename | sed 's/\.h5$//')
$BIN/datagen show-grasps "$DATA/demo/grasps" "$first" --out "$DATA/demo/grasps_$first.png"
