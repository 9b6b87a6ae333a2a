#!/usr/bin/env bash
# Thesis §5.2 as a recipe (Table 5.3): Contact-GraspNet vs Contact-GraspNet-CRV (curvature RGB as input
# features, ACRONYM-FORK01-CRV), both trained with depth augmentation on the same views, AP with the
# lowered thresholds on seen / similar / novel test scenes of the embedded library, next to the thesis.
# Usage: pipelines/reproduce_curvature.sh PROFILE DATA_DIR WORKERS     PROFILE: smoke | cpu | full
set -euo pipefail
PROFILE=${1:-smoke}; DATA=${2:-data}; WORKERS=${3:-2}
BIN=.venv/bin; OUT="$DATA/reproduce/curvature-$PROFILE"; RUNS="$OUT/runs"
SCHED=(); [ -n "${SCHEDULER:-}" ] && SCHED=(--scheduler "$SCHEDULER")
source "$(dirname "$0")/profiles.sh"
profile grasp "$PROFILE"
SECONDS=0
library_and_grasps
echo "== [$PROFILE] 2. ACRONYM-FORK01-CRV: training views with curvature channels and depth augmentation =="
$BIN/datagen scenes --variant fork01 --scenes "$TRAIN" "${OBJ[@]}" --library "$OUT/library" --grasps "$OUT/grasps" \
  --out "$OUT/train" --workers "$WORKERS" "${SCHED[@]}"
$BIN/datagen render --dataset "$OUT/train" --views-per-scene "$VIEWS" --depth-noise --features curvature \
  --out "$OUT/train-crv.zarr" --workers "$WORKERS" "${SCHED[@]}"
$BIN/datagen show-scene "$OUT/train" 0 --crv --out "$OUT/train_scene0_crv.png"
for split in seen similar novel; do
  $BIN/datagen scenes --variant fork01 --split "$split" --scenes "$TEST" "${OBJ[@]}" --seed 1000 \
    --library "$OUT/library" --grasps "$OUT/grasps" --out "$OUT/test-$split" --workers "$WORKERS"
  $BIN/datagen render --dataset "$OUT/test-$split" --views-per-scene "$VIEWS" --seed 1000 --features curvature \
    --out "$OUT/test-$split.zarr" --workers "$WORKERS"
done
echo "== [$PROFILE] 3. the same views, with and without the curvature input =="
$BIN/models train --model contact-graspnet --preset "$PRESET" --data "$OUT/train-crv.zarr" --out "$RUNS/cgn" --steps "$STEPS"
$BIN/models train --model contact-graspnet --preset "$PRESET" --features curvature --data "$OUT/train-crv.zarr" --out "$RUNS/cgn-crv" \
  --steps "$STEPS"
TABLE=()
for pair in "contact-graspnet + depth augmentation + th 0.18/0.15:cgn" \
            "contact-graspnet-crv + depth augmentation + th 0.18/0.15:cgn-crv"; do
  name=${pair%%:*}; run=${pair##*:}
  for split in seen similar novel; do
    $BIN/models predict --checkpoint "$RUNS/$run" --data "$OUT/test-$split.zarr" --out "$OUT/predictions/$run-$split" \
      --s-high 0.18 --s-low 0.15
    $BIN/evaluation ap --split "$split" --data "$OUT/test-$split.zarr" --predictions "$OUT/predictions/$run-$split" \
      --out "$OUT/reports/ap-$run-$split" --workers "$WORKERS"
    TABLE+=(--report "$name=$OUT/reports/ap-$run-$split")
  done
done
$BIN/evaluation table ap "${TABLE[@]}" --profile "$PROFILE" --out "$OUT/table_curvature"
echo "reproduce-curvature $PROFILE: ${SECONDS} s; table: $OUT/table_curvature.md"
echo "{\"profile\": \"$PROFILE\", \"seconds\": $SECONDS}" > "$OUT/timing.json"
