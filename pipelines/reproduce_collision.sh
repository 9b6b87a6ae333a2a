#!/usr/bin/env bash
# Thesis §5.3 as a recipe, all three stages, written as one table next to the thesis' numbers
# (Tables 5.7-5.9, Fig. 5.5-5.6). Only the three CLIs are called.
#   stage 1 (Table 5.7): the Collision-GraspNet presets trained on ACRONYM-FORK01-COL-style scenes of the
#     embedded library, tested on the held-out scenes, with MFCM and the occlusion-aware check beside them;
#   stage 2 (Table 5.8, Fig. 5.5-5.6): a Contact-GraspNet trained on FORK01 views with depth augmentation
#     predicts grasps (thresholds 0.18/0.15, the thesis' best run) on test frames; every prediction is labelled
#     on the full meshes (evaluation label-predictions) and classified by the presets, MFCM and occlusion-aware;
#   stage 3 (Table 5.9): the refiner perturbs the predictions it classifies colliding (threshold 0.5, random
#     tries, accepted below 0.5), re-checked on the meshes; greedy search and other settings are extra rows.
# The test frames are held-out FORK01 scenes of the embedded library, or a GraspNet-1Billion root (as the
# thesis): GRASPNET_ROOT=/data/graspnet [CAMERA=kinect] [GRASPNET_SPLIT=test]. CONTACT_RUN=runs/x reuses a
# trained Contact-GraspNet (e.g. reproduce-baseline's) instead of training one.
# Usage: pipelines/reproduce_collision.sh PROFILE DATA_DIR WORKERS     PROFILE: smoke | cpu | full
#   smoke  CI-sized (minutes): 6 seen objects, 12 COL scenes, short trainings, one faithful preset; the fast
#          CPU preset refines (a faithful preset classifies about one proposal per CPU second)
#   cpu    this machine (hours): 40 objects, 400 scenes, all ten presets at 200 steps, the thesis' three
#          stage-2 presets on 300 predictions, cgn-larger refining 10 of them
#   full   the thesis' sizes (a GPU box / Dask cluster): the whole library, 10,000 scenes of 8-12 objects, all ten
#          presets at 20,000 steps, Contact-GraspNet 144,000 iterations, every prediction classified,
#          cgn-larger refining (on GraspNet-1Billion: the thesis' nine scenes)
set -euo pipefail
PROFILE=${1:-smoke}; DATA=${2:-data}; WORKERS=${3:-2}
BIN=.venv/bin; OUT="$DATA/reproduce/collision-$PROFILE"; RUNS="$OUT/runs"
SCHED=(); [ -n "${SCHEDULER:-}" ] && SCHED=(--scheduler "$SCHEDULER")
source "$(dirname "$0")/profiles.sh"
profile collision "$PROFILE"
LIMIT_ARG=(); [ "$LIMIT" -gt 0 ] && LIMIT_ARG=(--limit "$LIMIT")
OBJ=(--min-objects "$MINOBJ" --max-objects "$MAXOBJ")
SECONDS=0
echo "== [$PROFILE] 1. library and physics-labelled object grasps (seen split) =="
$BIN/datagen objects --source pybullet "${LIMIT_ARG[@]}" --out "$OUT/library" --workers "$WORKERS"
$BIN/datagen grasps --library "$OUT/library" --split seen --grasps-per-object "$GRASPS" --out "$OUT/grasps" \
  --workers "$WORKERS" "${SCHED[@]}"
echo "== [$PROFILE] 2. $SCENES ACRONYM-FORK01-COL scenes ($MINOBJ-$MAXOBJ objects), $VIEWS view(s) each, depth noise =="
$BIN/datagen scenes --variant col --scenes "$SCENES" "${OBJ[@]}" --library "$OUT/library" --grasps "$OUT/grasps" \
  --out "$OUT/col" --workers "$WORKERS" "${SCHED[@]}"
$BIN/datagen render --dataset "$OUT/col" --views-per-scene "$VIEWS" --depth-noise --out "$OUT/col-views.zarr" \
  --workers "$WORKERS" "${SCHED[@]}"
$BIN/datagen validate "$OUT/col-views.zarr"
echo "== [$PROFILE] 3. Collision-GraspNet presets on the held-out scenes (Table 5.7) =="
V="$OUT/col-views.zarr"
$BIN/models train --preset cpu-small-fast --data "$V" --out "$RUNS/cpu-small-fast" --steps "$FAST" --max-test "$TEST"
$BIN/models train --preset cpu-small --data "$V" --out "$RUNS/cpu-small" --steps "$SMALL" --max-test "$TEST"
RESULTS=(--results cpu-small-fast="$RUNS/cpu-small-fast/test.npz" --results cpu-small="$RUNS/cpu-small/test.npz")
for p in $PRESETS; do
  $BIN/models train --preset "$p" --data "$V" --out "$RUNS/$p" --steps "$THESIS_STEPS" --max-test "$TEST"
  RESULTS+=(--results "$p=$RUNS/$p/test.npz")
done
[ -d "$RUNS/$REFINER" ] || $BIN/models train --preset "$REFINER" --data "$V" --out "$RUNS/$REFINER" --steps "$THESIS_STEPS" \
  --max-test "$TEST"
echo "== [$PROFILE] 4. the analytic baselines on the same held-out samples =="
$BIN/models filter --method mfcm --data "$V" --out "$RUNS/mfcm.npz" --max-test "$TEST"
$BIN/models filter --method occlusion-aware --data "$V" --out "$RUNS/occlusion.npz" --max-test "$TEST"
$BIN/evaluation collision "${RESULTS[@]}" --results mfcm="$RUNS/mfcm.npz" --results occlusion-aware="$RUNS/occlusion.npz" \
  --out "$OUT/reports/collision"
echo "== [$PROFILE] 5. the predicting Contact-GraspNet (FORK01 views, depth augmentation) and its test frames =="
if [ -z "${CONTACT_RUN:-}" ]; then
  $BIN/datagen scenes --variant fork01 --scenes "$CG_SCENES" "${OBJ[@]}" --library "$OUT/library" --grasps "$OUT/grasps" \
    --out "$OUT/fork01" --workers "$WORKERS" "${SCHED[@]}"
  $BIN/datagen render --dataset "$OUT/fork01" --views-per-scene "$VIEWS" --depth-noise --out "$OUT/fork01-views.zarr" \
    --workers "$WORKERS" "${SCHED[@]}"
  $BIN/models train --model contact-graspnet --preset "$CG_PRESET" --data "$OUT/fork01-views.zarr" --out "$RUNS/contact" \
    --steps "$CG_STEPS"
  CONTACT_RUN="$RUNS/contact"
fi
REFINE_SCENES=""
if [ -n "${GRASPNET_ROOT:-}" ]; then
  FRAMES="--graspnet-root $GRASPNET_ROOT --camera ${CAMERA:-kinect} --split ${GRASPNET_SPLIT:-test}"
  [ "$PROFILE" = full ] && REFINE_SCENES="--scene 100 --scene 114 --scene 129 --scene 130 --scene 144 --scene 159 --scene 160 --scene 174 --scene 189"
else
  $BIN/datagen scenes --variant fork01 --scenes "$TEST_SCENES" "${OBJ[@]}" --seed 1000 --library "$OUT/library" \
    --grasps "$OUT/grasps" --out "$OUT/test" --workers "$WORKERS"
  $BIN/datagen render --dataset "$OUT/test" --views-per-scene "$VIEWS" --seed 1000 --out "$OUT/test-views.zarr" \
    --workers "$WORKERS"
  FRAMES="--data $OUT/test-views.zarr"
fi
CLASSIFIERS=""
for p in $STAGE2 cpu-small cpu-small-fast; do CLASSIFIERS="$CLASSIFIERS $p=$RUNS/$p"; done
EXTRA="cpu-small-fast-greedy=$RUNS/cpu-small-fast:greedy:0.1:0.5"
[ "$REFINER" != cpu-small-fast ] && EXTRA="$EXTRA cpu-small-fast=$RUNS/cpu-small-fast:random:0.5:0.5"
COL_REPORT="$OUT/reports/collision" TABLE="$OUT/table_collision" P_OUT="$OUT/predictions"
OUT="$P_OUT" CONTACT_RUN="$CONTACT_RUN" FRAMES="$FRAMES" CLASSIFIERS="$CLASSIFIERS" \
  REFINER="$REFINER=$RUNS/$REFINER" EXTRA_REFINE="$EXTRA" PRED_GRASPS="$PRED_GRASPS" MAX_CLASSIFY="$MAX_CLASSIFY" \
  REFINE_MAX="$REFINE_MAX" REFINE_SCENES="$REFINE_SCENES" WORKERS="$WORKERS" COL_REPORT="$COL_REPORT" \
  COL_VIEWS="$V" PROFILE="$PROFILE" TABLE="$TABLE" BIN="$BIN" bash "$(dirname "$0")/collision_predictions.sh"
echo "reproduce-collision $PROFILE: ${SECONDS} s; table: $OUT/table_collision.md"
echo "{\"profile\": \"$PROFILE\", \"seconds\": $SECONDS}" > "$OUT/timing.json"
