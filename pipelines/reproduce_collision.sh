#!/usr/bin/env bash
# Thesis §5.3 as a recipe: Collision-GraspNet presets (Tables 5.4-5.7), the MFCM and occlusion-aware
# baselines on the same held-out samples (Table 5.8, Fig. 5.5) and refinement (Table 5.9), written as
# one table next to the thesis' numbers. Only the three CLIs are called.
# Usage: pipelines/reproduce_collision.sh PROFILE DATA_DIR WORKERS     PROFILE: smoke | cpu | full
#   smoke  CI-sized: 6 seen objects, 12 COL scenes, short trainings, one faithful preset (minutes)
#   cpu    this machine: 40 objects, 400 scenes, the fast + small CPU presets and all ten thesis
#          presets at 200 steps (hours)
#   full   the thesis' sizes for a GPU box / Dask cluster: the whole embedded library, 10,000 scenes,
#          all ten presets at 20,000 steps (days on one CPU; run with SCHEDULER=tcp://... for datagen)
set -euo pipefail
PROFILE=${1:-smoke}; DATA=${2:-data}; WORKERS=${3:-2}
BIN=.venv/bin; OUT="$DATA/reproduce/collision-$PROFILE"; RUNS="$OUT/runs"
SCHED=(); [ -n "${SCHEDULER:-}" ] && SCHED=(--scheduler "$SCHEDULER")
THESIS_PRESETS="cgn-baseline cgn-pts-up cgn-rad-down cgn-pts-up-rad-down cgn-lr-up cgn-decay-up cgn-pts-up-rad-downdown cgn-lr-up-decay-up cgn-lr-cosine cgn-larger"
case "$PROFILE" in
  smoke) LIMIT=6;  GRASPS=32;   SCENES=12;    VIEWS=1; FAST=150;   SMALL=10;  PRESETS="cgn-baseline"; THESIS_STEPS=1;     TEST=24;   REFINE=200 ;;
  cpu)   LIMIT=40; GRASPS=128;  SCENES=400;   VIEWS=2; FAST=3000;  SMALL=300; PRESETS="$THESIS_PRESETS"; THESIS_STEPS=200; TEST=600; REFINE=2000 ;;
  full)  LIMIT=0;  GRASPS=2000; SCENES=10000; VIEWS=4; FAST=20000; SMALL=20000; PRESETS="$THESIS_PRESETS"; THESIS_STEPS=20000; TEST=4000; REFINE=50000 ;;
  *) echo "unknown PROFILE '$PROFILE': use smoke, cpu or full" >&2; exit 2 ;;
esac
LIMIT_ARG=(); [ "$LIMIT" -gt 0 ] && LIMIT_ARG=(--limit "$LIMIT")
SECONDS=0
echo "== [$PROFILE] 1. library and physics-labelled object grasps (seen split) =="
$BIN/datagen objects --source pybullet "${LIMIT_ARG[@]}" --out "$OUT/library" --workers "$WORKERS"
$BIN/datagen grasps --library "$OUT/library" --split seen --grasps-per-object "$GRASPS" --out "$OUT/grasps" \
  --workers "$WORKERS" "${SCHED[@]}"
echo "== [$PROFILE] 2. $SCENES ACRONYM-FORK01-COL scenes, $VIEWS view(s) each, depth noise =="
$BIN/datagen scenes --variant col --scenes "$SCENES" --min-objects 4 --library "$OUT/library" --grasps "$OUT/grasps" \
  --out "$OUT/col" --workers "$WORKERS" "${SCHED[@]}"
$BIN/datagen render --dataset "$OUT/col" --views-per-scene "$VIEWS" --depth-noise --out "$OUT/col-views.zarr" \
  --workers "$WORKERS" "${SCHED[@]}"
$BIN/datagen validate "$OUT/col-views.zarr"
echo "== [$PROFILE] 3. Collision-GraspNet presets on the held-out scenes =="
V="$OUT/col-views.zarr"
$BIN/models train --preset cpu-small-fast --data "$V" --out "$RUNS/cpu-small-fast" --steps "$FAST" --max-test "$TEST"
$BIN/models train --preset cpu-small --data "$V" --out "$RUNS/cpu-small" --steps "$SMALL" --max-test "$TEST"
RESULTS=(--results cpu-small-fast="$RUNS/cpu-small-fast/test.npz" --results cpu-small="$RUNS/cpu-small/test.npz")
for p in $PRESETS; do
  $BIN/models train --preset "$p" --data "$V" --out "$RUNS/$p" --steps "$THESIS_STEPS" --max-test "$TEST"
  RESULTS+=(--results "$p=$RUNS/$p/test.npz")
done
echo "== [$PROFILE] 4. the analytic baselines on the same samples =="
$BIN/models filter --method mfcm --data "$V" --out "$RUNS/mfcm.npz" --max-test "$TEST"
$BIN/models filter --method occlusion-aware --data "$V" --out "$RUNS/occlusion.npz" --max-test "$TEST"
$BIN/evaluation collision "${RESULTS[@]}" --results mfcm="$RUNS/mfcm.npz" --results occlusion-aware="$RUNS/occlusion.npz" \
  --out "$OUT/reports/collision"
echo "== [$PROFILE] 5. refinement of proposals classified colliding, re-checked on the full meshes =="
$BIN/models refine --checkpoint "$RUNS/cpu-small-fast" --data "$V" --tries 100 --search greedy --accept 0.1 \
  --out "$RUNS/refined.npz" --max-test "$REFINE"
$BIN/evaluation recheck --data "$V" --refined "$RUNS/refined.npz" --out "$RUNS/refined-checked.npz"
$BIN/evaluation refine --results "$RUNS/refined-checked.npz" --out "$OUT/reports/refine"
$BIN/evaluation table collision --collision "$OUT/reports/collision" --refine "$OUT/reports/refine" --data "$V" --profile "$PROFILE" \
  --out "$OUT/table_collision"
echo "reproduce-collision $PROFILE: ${SECONDS} s; table: $OUT/table_collision.md"
echo "{\"profile\": \"$PROFILE\", \"seconds\": $SECONDS}" > "$OUT/timing.json"
