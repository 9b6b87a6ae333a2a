#!/usr/bin/env bash
# Thesis §5.1 as a recipe (Table 5.2 rows): Contact-GraspNet trained on ACRONYM-FORK01 views, with and
# without depth augmentation, inferred with the default (0.23/0.19) and the lowered (0.18/0.15)
# thresholds, and with the MFCM post-filter; GraspNet-1Billion AP on seen / similar / novel test scenes
# of the embedded library, next to the thesis' rows (Table 5.1: the GraspNet baseline with and without
# the MFCM post-filter, trained on the same views). The thesis tested on real GraspNet-1Billion scenes.
# Usage: pipelines/reproduce_baseline.sh PROFILE DATA_DIR WORKERS     PROFILE: smoke | cpu | full
set -euo pipefail
PROFILE=${1:-smoke}; DATA=${2:-data}; WORKERS=${3:-2}
BIN=.venv/bin; OUT="$DATA/reproduce/baseline-$PROFILE"; RUNS="$OUT/runs"
SCHED=(); [ -n "${SCHEDULER:-}" ] && SCHED=(--scheduler "$SCHEDULER")
source "$(dirname "$0")/profiles.sh"
profile grasp "$PROFILE"
SECONDS=0
library_and_grasps
echo "== [$PROFILE] 2. training scenes (seen objects) rendered plain and with depth augmentation =="
$BIN/datagen scenes --variant fork01 --scenes "$TRAIN" "${OBJ[@]}" --library "$OUT/library" --grasps "$OUT/grasps" \
  --out "$OUT/train" --workers "$WORKERS" "${SCHED[@]}"
$BIN/datagen render --dataset "$OUT/train" --views-per-scene "$VIEWS" --out "$OUT/train-views.zarr" --workers "$WORKERS" "${SCHED[@]}"
$BIN/datagen render --dataset "$OUT/train" --views-per-scene "$VIEWS" --depth-noise --out "$OUT/train-views-aug.zarr" \
  --workers "$WORKERS" "${SCHED[@]}"
echo "== [$PROFILE] 3. test scenes per split (their own seed) =="
for split in seen similar novel; do
  $BIN/datagen scenes --variant fork01 --split "$split" --scenes "$TEST" "${OBJ[@]}" --seed 1000 \
    --library "$OUT/library" --grasps "$OUT/grasps" --out "$OUT/test-$split" --workers "$WORKERS"
  $BIN/datagen render --dataset "$OUT/test-$split" --views-per-scene "$VIEWS" --seed 1000 --out "$OUT/test-$split.zarr" \
    --workers "$WORKERS"
done
echo "== [$PROFILE] 4. Contact-GraspNet, plain and with depth augmentation; the GraspNet baseline =="
$BIN/models train --model contact-graspnet --preset "$PRESET" --data "$OUT/train-views.zarr" --out "$RUNS/cgn" --steps "$STEPS"
$BIN/models train --model contact-graspnet --preset "$PRESET" --data "$OUT/train-views-aug.zarr" --out "$RUNS/cgn-aug" --steps "$STEPS"
$BIN/models train --model graspnet --preset "$GN_PRESET" --data "$OUT/train-views.zarr" --out "$RUNS/graspnet" --steps "$GN_STEPS"
echo "== [$PROFILE] 5. predictions and GraspNet-1Billion AP per split =="
TABLE=()
row() {  # row NAME RUN EXTRA_PREDICT_ARGS...
  local name=$1 run=$2; shift 2
  local tag; tag=$(echo "$name" | tr -cs 'a-z0-9' '-' | sed 's/-$//')
  for split in seen similar novel; do
    $BIN/models predict --checkpoint "$RUNS/$run" --data "$OUT/test-$split.zarr" --out "$OUT/predictions/$tag-$split" "$@"
    $BIN/evaluation ap --split "$split" --data "$OUT/test-$split.zarr" --predictions "$OUT/predictions/$tag-$split" \
      --out "$OUT/reports/ap-$tag-$split" --workers "$WORKERS"
    TABLE+=(--report "$name=$OUT/reports/ap-$tag-$split")
  done
}
row "graspnet" graspnet
row "graspnet+mfcm" graspnet --collision mfcm
row "contact-graspnet" cgn
row "contact-graspnet + th 0.18/0.15" cgn --s-high 0.18 --s-low 0.15
row "contact-graspnet + depth augmentation" cgn-aug
row "contact-graspnet + depth augmentation + th 0.18/0.15" cgn-aug --s-high 0.18 --s-low 0.15
row "contact-graspnet + depth augmentation + th 0.18/0.15 + mfcm" cgn-aug --s-high 0.18 --s-low 0.15 --collision mfcm
$BIN/evaluation table ap "${TABLE[@]}" --profile "$PROFILE" --out "$OUT/table_baseline"
echo "reproduce-baseline $PROFILE: ${SECONDS} s; table: $OUT/table_baseline.md"
echo "{\"profile\": \"$PROFILE\", \"seconds\": $SECONDS}" > "$OUT/timing.json"
