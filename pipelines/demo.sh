#!/usr/bin/env bash
# The embedded end-to-end run: the longest pipeline that works today.
# Usage: pipelines/demo.sh DATA_DIR WORKERS
set -euo pipefail
DATA=${1:-data}; WORKERS=${2:-2}
BIN=.venv/bin
echo "== 1. object library from pybullet_data (a subset of each split for the demo) =="
$BIN/datagen objects --source pybullet --limit 40 --out "$DATA/demo/library" --workers "$WORKERS"
$BIN/datagen validate "$DATA/demo/library"
