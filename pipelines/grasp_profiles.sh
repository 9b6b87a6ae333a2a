# Shared by reproduce_baseline.sh and reproduce_curvature.sh (sourced): the grasp-learning profile
# sizes and stage 1 (library + physics-labelled object grasps of every split).
# Needs PROFILE, OUT, WORKERS, BIN, SCHED; sets LIMIT GRASPS TRAIN TEST VIEWS STEPS GN_STEPS PRESET GN_PRESET OBJ.
#   STEPS     Contact-GraspNet optimiser steps (full: the thesis' 144,000 iterations at batch 3, §4.1.2.4)
#   GN_STEPS  GraspNet baseline steps (full: 200,000; the release trains 18 epochs of GraspNet-1Billion)
#   OBJ       objects per scene: 8-12 in full (ACRONYM-FORK01, §4.1.2.5); the CPU profiles allow 4-12 so that
#             the few objects of a small library still fill scenes (a deviation, in the tables' data line)
case "$PROFILE" in
  smoke) LIMIT=8;  GRASPS=32;   TRAIN=12;    TEST=2;   VIEWS=1; STEPS=20;     GN_STEPS=20;     PRESET=cpu-small; GN_PRESET=cpu-small
         OBJ=(--min-objects 4 --max-objects 12) ;;
  cpu)   LIMIT=40; GRASPS=128;  TRAIN=400;   TEST=20;  VIEWS=2; STEPS=3000;   GN_STEPS=3000;   PRESET=cpu-small; GN_PRESET=cpu-small
         OBJ=(--min-objects 4 --max-objects 12) ;;
  full)  LIMIT=0;  GRASPS=2000; TRAIN=10000; TEST=100; VIEWS=4; STEPS=144000; GN_STEPS=200000; PRESET=thesis;    GN_PRESET=released
         OBJ=(--min-objects 8 --max-objects 12) ;;
  *) echo "unknown PROFILE '$PROFILE': use smoke, cpu or full" >&2; exit 2 ;;
esac

library_and_grasps() {
  local limit_arg=()
  [ "$LIMIT" -gt 0 ] && limit_arg=(--limit "$LIMIT")
  echo "== [$PROFILE] 1. library and physics-labelled object grasps (all splits) =="
  $BIN/datagen objects --source pybullet "${limit_arg[@]}" --out "$OUT/library" --workers "$WORKERS"
  $BIN/datagen grasps --library "$OUT/library" --grasps-per-object "$GRASPS" --out "$OUT/grasps" --workers "$WORKERS" \
    "${SCHED[@]}"
}
