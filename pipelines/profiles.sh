# The recipes' profiles (smoke | cpu | full), every size defined here once (sourced by the recipes).
#   profile grasp PROFILE      reproduce_baseline.sh, reproduce_curvature.sh: sets LIMIT GRASPS TRAIN TEST VIEWS
#                              STEPS GN_STEPS PRESET GN_PRESET OBJ
#     STEPS     Contact-GraspNet optimiser steps (full: the thesis' 144,000 iterations at batch 3, §4.1.2.4)
#     GN_STEPS  GraspNet baseline steps (full: 200,000; the release trains 18 epochs of GraspNet-1Billion)
#     OBJ       objects per scene: 8-12 in full (ACRONYM-FORK01, §4.1.2.5); the CPU profiles allow 4-12 so that
#               the few objects of a small library still fill scenes (a deviation, in the tables' data line)
#   profile collision PROFILE  reproduce_collision.sh (thesis §5.3): sets LIMIT GRASPS SCENES VIEWS FAST SMALL PRESETS
#                              THESIS_STEPS TEST MINOBJ MAXOBJ CG_SCENES CG_PRESET CG_STEPS TEST_SCENES PRED_GRASPS
#                              MAX_CLASSIFY STAGE2 REFINER REFINE_MAX (the variables are described there)
#   library_and_grasps         stage 1 of the grasp recipes (needs PROFILE OUT WORKERS BIN SCHED LIMIT GRASPS)
THESIS_PRESETS="cgn-baseline cgn-pts-up cgn-rad-down cgn-pts-up-rad-down cgn-lr-up cgn-decay-up cgn-pts-up-rad-downdown cgn-lr-up-decay-up cgn-lr-cosine cgn-larger"
STAGE2_PRESETS="cgn-pts-up-rad-down cgn-pts-up-rad-downdown cgn-larger"  # the best of each set (§5.3.2)
profile() {
  case "$1:$2" in
    grasp:smoke)  LIMIT=8;  GRASPS=32;   TRAIN=12;    TEST=2;   VIEWS=1; STEPS=20;     GN_STEPS=20;     PRESET=cpu-small; GN_PRESET=cpu-small
        OBJ=(--min-objects 4 --max-objects 12) ;;
    grasp:cpu)    LIMIT=40; GRASPS=128;  TRAIN=400;   TEST=20;  VIEWS=2; STEPS=3000;   GN_STEPS=3000;   PRESET=cpu-small; GN_PRESET=cpu-small
        OBJ=(--min-objects 4 --max-objects 12) ;;
    grasp:full)   LIMIT=0;  GRASPS=2000; TRAIN=10000; TEST=100; VIEWS=4; STEPS=144000; GN_STEPS=200000; PRESET=thesis;    GN_PRESET=released
        OBJ=(--min-objects 8 --max-objects 12) ;;
    collision:smoke) LIMIT=6;  GRASPS=32;   SCENES=12;    VIEWS=1; FAST=80;    SMALL=10;  PRESETS="cgn-baseline"; THESIS_STEPS=1
        TEST=24;  MINOBJ=4; MAXOBJ=6;  CG_SCENES=4;    CG_PRESET=cpu-small; CG_STEPS=8;      TEST_SCENES=2
        PRED_GRASPS=48;   MAX_CLASSIFY=16;  STAGE2="cgn-baseline"; REFINER=cpu-small-fast; REFINE_MAX=48 ;;
    collision:cpu)   LIMIT=40; GRASPS=128;  SCENES=400;   VIEWS=2; FAST=3000;  SMALL=300; PRESETS="$THESIS_PRESETS"; THESIS_STEPS=200
        TEST=600; MINOBJ=4; MAXOBJ=12; CG_SCENES=400;  CG_PRESET=cpu-small; CG_STEPS=3000;   TEST_SCENES=20
        PRED_GRASPS=2048; MAX_CLASSIFY=300; STAGE2="$STAGE2_PRESETS"; REFINER=cgn-larger; REFINE_MAX=10 ;;
    collision:full)  LIMIT=0;  GRASPS=2000; SCENES=10000; VIEWS=4; FAST=20000; SMALL=20000; PRESETS="$THESIS_PRESETS"; THESIS_STEPS=20000
        TEST=4000; MINOBJ=8; MAXOBJ=12; CG_SCENES=10000; CG_PRESET=thesis;   CG_STEPS=144000; TEST_SCENES=100
        PRED_GRASPS=2048; MAX_CLASSIFY="";  STAGE2="$STAGE2_PRESETS"; REFINER=cgn-larger; REFINE_MAX="" ;;
    *) echo "unknown PROFILE '$2' for the $1 recipes: use smoke, cpu or full" >&2; exit 2 ;;
  esac
}

library_and_grasps() {
  local limit_arg=()
  [ "$LIMIT" -gt 0 ] && limit_arg=(--limit "$LIMIT")
  echo "== [$PROFILE] 1. library and physics-labelled object grasps (all splits) =="
  $BIN/datagen objects --source pybullet "${limit_arg[@]}" --out "$OUT/library" --workers "$WORKERS"
  $BIN/datagen grasps --library "$OUT/library" --grasps-per-object "$GRASPS" --out "$OUT/grasps" --workers "$WORKERS" \
    "${SCHED[@]}"
}
