#!/usr/bin/env bash
# Stages 1-2 on the embedded pybullet_data objects: a small library and its physics-labelled grasps.
# Resumable: a rerun skips finished objects. Usage: pipelines/embedded_grasps.sh DATA_DIR WORKERS
set -euo pipefail
DATA=${1:-data}; WORKERS=${2:-2}
BIN=.venv/bin
echo "== 1. object library from pybullet_data (the first 20 objects of each split) =="
$BIN/datagen objects --source pybullet --limit 20 --out "$DATA/demo/library" --workers "$WORKERS"
$BIN/datagen validate "$DATA/demo/library"

echo "== 2. object grasps: antipodal sampling + pybullet shake labels (ACRONYM .h5): 12 'seen', all 15 'novel' =="
$BIN/datagen grasps --library "$DATA/demo/library" --split seen --limit 12 --grasps-per-object 64 \
  --out "$DATA/demo/grasps" --workers "$WORKERS"
$BIN/datagen grasps --library "$DATA/demo/library" --split novel --grasps-per-object 64 \
  --out "$DATA/demo/grasps" --workers "$WORKERS"
