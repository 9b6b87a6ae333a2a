#!/usr/bin/env bash
# The `cpu` training profile (issue 23): Contact-GraspNet, the GraspNet baseline and the fast
# Collision-GraspNet trained on this 2-core machine, data generation included, on one core (one
# intra-op thread: docs/learning.md §2), then AP on seen / similar / novel test views (the novel ones
# hold the demo's embedded benchmark), both generators also filtered by MFCM and by the trained
# Collision-GraspNet.
# Every choice here is measured in docs/learning.md.
#   data:   the demo's library (20 objects per split); 512 physics-labelled grasps per seen object
#           (the demo has 64: 4.3x the positive-label density, docs/learning.md §1); SCENES FORK01
#           scenes of the seen objects, 2 views each; COL_SCENES COL scenes of the same objects and
#           grasps, 2 views each with depth noise (the collision model's data)
#   models: the `cpu` presets (cpu-small on the support plane's frame, <= 20 % support points, its
#           sides left out), STEPS / GN_STEPS optimiser steps, seed SEED, snapshots for the curves;
#           Collision-GraspNet cpu-small-fast, COL_STEPS steps (docs/learning.md §6: 0.906 held out
#           after 6000 steps on the recipe's 160 COL scenes)
#   val:    VAL_SCENES FORK01 scenes of the seen objects (seed 2000), 2 views each: the learning curves
#           that chose STEPS (docs/learning.md §10), never the test splits
#   test:   TEST_SCENES scenes x 2 views per split (seen, similar: seed 1000; novel: seed 0, whose first 8
#           scenes are the demo's embedded benchmark, also scored alone as `embedded`), AP with its 95 % CI
#           over views (benchmarks/learning_eval.py) -> DATA/cpu/reports/learning_eval.json
# Stages are skipped when their output exists (a rerun resumes): after changing a setting, remove
# what it makes (e.g. test-*, predictions/ for another TEST_SCENES; `models train` refuses a run
# folder already past the asked steps). SHIP=DIR also writes the three
# trained models as small, provenance-stamped checkpoints (scripts/ship_checkpoint.py) into DIR.
# Usage: pipelines/train_cpu.sh DATA_DIR [SCENES] [STEPS] [GN_STEPS] [SEED]
set -euo pipefail
DATA=${1:-data}; SCENES=${2:-400}; STEPS=${3:-1000}; GN_STEPS=${4:-800}; SEED=${5:-0}
GRASPS=${GRASPS:-512}; SNAP=${SNAP:-250}; GN_SNAP=${GN_SNAP:-100}; STAGES=${STAGES:-data train eval}
COL_SCENES=${COL_SCENES:-160}; COL_STEPS=${COL_STEPS:-6000}; COL_SNAP=${COL_SNAP:-500}
TEST_SCENES=${TEST_SCENES:-48}; VAL_SCENES=${VAL_SCENES:-24}
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
BIN=.venv/bin; OUT="$DATA/cpu"; RUNS="$OUT/runs"; LIB="$DATA/demo/library"
want() { [[ " $STAGES " == *" $1 "* ]]; }
RECIPE="pipelines/train_cpu.sh DATA $SCENES $STEPS $GN_STEPS $SEED (GRASPS=$GRASPS COL_SCENES=$COL_SCENES COL_STEPS=$COL_STEPS)"

if want data; then
  echo "== [cpu] 1. the demo's library and novel grasps, $GRASPS grasps per seen object, 64 per similar one =="
  bash pipelines/embedded_grasps.sh "$DATA" 1
  $BIN/datagen grasps --library "$LIB" --split seen --grasps-per-object "$GRASPS" --out "$OUT/grasps" --seed "$SEED"
  $BIN/datagen grasps --library "$LIB" --split similar --grasps-per-object 64 --out "$OUT/grasps-similar"
  echo "== [cpu] 2. $SCENES training scenes (FORK01, seen objects), 2 views each =="
  [ -d "$OUT/train" ] || $BIN/datagen scenes --variant fork01 --scenes "$SCENES" --library "$LIB" --grasps "$OUT/grasps" \
    --out "$OUT/train" --seed "$SEED"
  [ -d "$OUT/train-views.zarr" ] || $BIN/datagen render --dataset "$OUT/train" --views-per-scene 2 \
    --out "$OUT/train-views.zarr" --seed "$SEED"
  echo "== [cpu] 3. validation views (seen objects, seed 2000); test views: seen and similar (seed 1000), novel (seed 0) =="
  [ -d "$OUT/val" ] || $BIN/datagen scenes --variant fork01 --split seen --scenes "$VAL_SCENES" --seed 2000 \
    --library "$LIB" --grasps "$OUT/grasps" --out "$OUT/val"
  [ -d "$OUT/val.zarr" ] || $BIN/datagen render --dataset "$OUT/val" --views-per-scene 2 --seed 2000 --out "$OUT/val.zarr"
  # before 22d1525 test-novel.zarr was a link to the demo's 16 views: the 48-scene store replaces it
  if [ -L "$OUT/test-novel.zarr" ]; then rm "$OUT/test-novel.zarr"; fi
  for split in seen similar novel; do
    g="$OUT/grasps"; seed=1000
    [ "$split" = similar ] && g="$OUT/grasps-similar"
    [ "$split" = novel ] && g="$DATA/demo/grasps" && seed=0  # the demo's scenes are its first 8
    [ -d "$OUT/test-$split" ] || $BIN/datagen scenes --variant fork01 --split "$split" --scenes "$TEST_SCENES" \
      --seed $seed --library "$LIB" --grasps "$g" --out "$OUT/test-$split"
    [ -d "$OUT/test-$split.zarr" ] || $BIN/datagen render --dataset "$OUT/test-$split" --views-per-scene 2 \
      --seed $seed --out "$OUT/test-$split.zarr"
  done
  [ -d "$DATA/demo/novel" ] || $BIN/datagen scenes --variant fork01 --split novel --scenes 8 --library "$LIB" \
    --grasps "$DATA/demo/grasps" --out "$DATA/demo/novel"
  [ -d "$DATA/demo/novel-views.zarr" ] || $BIN/datagen render --dataset "$DATA/demo/novel" --views-per-scene 2 \
    --out "$DATA/demo/novel-views.zarr"
  ln -sfn "$(realpath "$DATA/demo/novel-views.zarr")" "$OUT/test-embedded.zarr"
  echo "== [cpu] 4. $COL_SCENES COL scenes (seen objects), 2 views each with depth noise =="
  [ -d "$OUT/col" ] || $BIN/datagen scenes --variant col --scenes "$COL_SCENES" --library "$LIB" --grasps "$OUT/grasps" \
    --out "$OUT/col" --seed "$SEED"
  [ -d "$OUT/col-views.zarr" ] || $BIN/datagen render --dataset "$OUT/col" --views-per-scene 2 --depth-noise \
    --out "$OUT/col-views.zarr" --seed "$SEED"
fi

if want train; then
  echo "== [cpu] 5. Contact-GraspNet ($STEPS steps), the GraspNet baseline ($GN_STEPS steps), Collision-GraspNet ($COL_STEPS steps) =="
  # one after the other; each is one core's work, so two of them may run side by side on two cores
  # (the shipped files were: the same commands, the same weights)
  mkdir -p "$RUNS"  # what the shipped checkpoints record as their commit: the code that trained them
  printf '{"commit": "%s", "dirty": %s, "recipe": "%s"}\n' "$(git rev-parse HEAD)" \
    "$([ -n "$(git status --porcelain --untracked-files=no)" ] && echo true || echo false)" "$RECIPE" > "$RUNS/trained_at.json"
  $BIN/models train --model contact-graspnet --preset cpu --data "$OUT/train-views.zarr" --out "$RUNS/contact" \
    --steps "$STEPS" --seed "$SEED" --snapshot-every "$SNAP"
  $BIN/models train --model graspnet --preset cpu --data "$OUT/train-views.zarr" --out "$RUNS/graspnet" \
    --steps "$GN_STEPS" --seed "$SEED" --snapshot-every "$GN_SNAP"
  $BIN/models train --model collision-graspnet --preset cpu-small-fast --data "$OUT/col-views.zarr" \
    --out "$RUNS/collision" --steps "$COL_STEPS" --seed "$SEED" --snapshot-every "$COL_SNAP"
fi

if want eval; then
  echo "== [cpu] 6. predictions per split, GraspNet-1Billion AP with the 95 % CI of the mean over views =="
  # Both generators write the Panda's full opening (models predict's default --opening; GraspNet's width
  # head learns the contact width, docs/learning.md §13).
  # Contact-GraspNet tops up from every centre (--s-low 0): after a CPU budget its scores stay low
  # (docs/learning.md §4), and AP ranks by score, so the thesis' s > 0.19 only throws grasps away.
  ROWS=()
  for split in seen similar novel embedded; do
    for row in "contact-graspnet:contact:" "contact-graspnet + mfcm:contact:mfcm" \
               "contact-graspnet + collision-graspnet:contact:collision" "graspnet:graspnet:" \
               "graspnet + mfcm:graspnet:mfcm" "graspnet + collision-graspnet:graspnet:collision"; do
      IFS=: read -r name run filter <<< "$row"
      tag="$run${filter:+-$filter}-$split"
      args=(); [ -n "$filter" ] && args=(--collision "$filter")
      [ "$filter" = collision ] && args=(--collision "$RUNS/collision")
      [ "$run" = contact ] && args+=(--s-low 0)
      [ -d "$OUT/predictions/$tag" ] || $BIN/models predict --checkpoint "$RUNS/$run" --data "$OUT/test-$split.zarr" \
        "${args[@]}" --out "$OUT/predictions/$tag"
      ROWS+=("{\"name\": \"$name\", \"split\": \"$split\", \"predictions\": \"$OUT/predictions/$tag\", \"data\": \"$OUT/test-$split.zarr\"}")
    done
    # the reference: the views' own labelled grasps scored by the same protocol
    [ -d "$OUT/predictions/oracle-$split" ] || $BIN/evaluation oracle --data "$OUT/test-$split.zarr" \
      --out "$OUT/predictions/oracle-$split"
    ROWS+=("{\"name\": \"oracle (the views' labelled grasps)\", \"split\": \"$split\", \"predictions\": \"$OUT/predictions/oracle-$split\", \"data\": \"$OUT/test-$split.zarr\"}")
  done
  (IFS=,; echo "{\"what\": \"the cpu profile: AP per split (${RECIPE})\", \"rows\": [${ROWS[*]}]}") > "$OUT/eval_spec.json"
  .venv/bin/python benchmarks/learning_eval.py "$OUT/reports/learning_eval.json" "$OUT/eval_spec.json" \
    --figure "$OUT/reports/learning_outcomes_novel.png" novel
fi

if [ -n "${SHIP:-}" ]; then
  for run in contact:$SNAP:train-views graspnet:$GN_SNAP:train-views collision:$COL_SNAP:col-views; do
    IFS=: read -r name snap store <<< "$run"
    .venv/bin/python scripts/ship_checkpoint.py "$RUNS/$name" "$SHIP/$name-cpu.pt" --recipe "$RECIPE" \
      --data "$OUT/$store.zarr" --check-step "$snap"
  done
fi
