#!/usr/bin/env bash
# Thesis §5.3.2-5.3.3 (stages 2 and 3) on real predictions: a Contact-GraspNet predicts grasps on test
# frames, every prediction is labelled on the full scene meshes, the Collision-GraspNet presets, MFCM and
# the occlusion-aware check classify them (Table 5.8, Fig. 5.5-5.6), and the refiner perturbs the ones it
# classifies colliding, re-checked on the meshes (Table 5.9). Only the three CLIs are called.
# Called by reproduce_collision.sh; runs on its own with these variables:
#   OUT          output folder (predictions/, labels.npz, scores/, refined/, reports/)
#   CONTACT_RUN  the Contact-GraspNet run (or checkpoint) that predicts
#   FRAMES       the frames: "--data VIEWS" or "--graspnet-root ROOT --camera C --split S"
#   CLASSIFIERS  space-separated NAME=RUN of Collision-GraspNet runs (thesis: the best of each set)
#   REFINER      NAME=RUN refining with the thesis' settings (thesis: cgn-larger, threshold 0.5, random, 100 tries)
#   EXTRA_REFINE optional, space-separated NAME=RUN:SEARCH:ACCEPT:THRESHOLD (labelled extra rows)
#   PRED_GRASPS MAX_CLASSIFY REFINE_MAX TRIES REFINE_SCENES (optional "--scene 100 --scene 114 ..."), WORKERS
#   COL_REPORT COL_VIEWS (optional: Table 5.7's held-out COL report and its views), PROFILE, TABLE (its path)
set -euo pipefail
BIN=${BIN:-.venv/bin}
: "${OUT:?}" "${CONTACT_RUN:?}" "${FRAMES:?}" "${CLASSIFIERS:?}" "${REFINER:?}"
PRED_GRASPS=${PRED_GRASPS:-2048}; TRIES=${TRIES:-100}; WORKERS=${WORKERS:-1}
read -r -a SRC <<< "$FRAMES"
read -r -a SCENES_ARG <<< "${REFINE_SCENES:-}"
CAP=(); [ -n "${MAX_CLASSIFY:-}" ] && CAP=(--max-samples "$MAX_CLASSIFY")
RCAP=(); [ -n "${REFINE_MAX:-}" ] && RCAP=(--max-test "$REFINE_MAX")
mkdir -p "$OUT/scores" "$OUT/refined" "$OUT/reports"
echo "== stage 2: Contact-GraspNet predictions (thresholds 0.18/0.15, up to $PRED_GRASPS grasps), labelled on the meshes =="
$BIN/models predict --checkpoint "$CONTACT_RUN" "${SRC[@]}" --out "$OUT/predictions" --s-high 0.18 --s-low 0.15 \
  --grasps "$PRED_GRASPS"
$BIN/evaluation label-predictions "${SRC[@]}" --predictions "$OUT/predictions" --out "$OUT/labels.npz" --workers "$WORKERS"
echo "== stage 2: Collision-GraspNet presets vs MFCM vs occlusion-aware on the same predictions =="
RESULTS=()
for item in $CLASSIFIERS mfcm=mfcm occlusion-aware=occlusion-aware; do
  name=${item%%=*}; run=${item#*=}
  $BIN/models classify-predictions --method "$run" "${SRC[@]}" --predictions "$OUT/predictions" --labels "$OUT/labels.npz" \
    "${CAP[@]}" --out "$OUT/scores/$name.npz"
  RESULTS+=(--results "$name=$OUT/scores/$name.npz")
done
$BIN/evaluation collision "${RESULTS[@]}" --also-threshold 0.046 --out "$OUT/reports/predictions"
echo "== stage 3: refinement of the predictions classified colliding, re-checked on the meshes =="
refine_run() {  # refine_run NAME RUN SEARCH ACCEPT THRESHOLD
  $BIN/models refine --checkpoint "$2" "${SRC[@]}" --predictions "$OUT/predictions" --labels "$OUT/labels.npz" \
    --search "$3" --accept "$4" --threshold "$5" --tries "$TRIES" "${RCAP[@]}" "${SCENES_ARG[@]}" \
    --out "$OUT/refined/$1.npz"
  $BIN/evaluation recheck "${SRC[@]}" --refined "$OUT/refined/$1.npz" --out "$OUT/refined/$1-checked.npz"
  $BIN/evaluation refine --results "$OUT/refined/$1-checked.npz" --out "$OUT/reports/refine-$1"
}
refine_run "${REFINER%%=*}" "${REFINER#*=}" random 0.5 0.5
EXTRA=()
for item in ${EXTRA_REFINE:-}; do
  name=${item%%=*}; rest=${item#*=}
  IFS=: read -r run search accept threshold <<< "$rest"
  refine_run "$name" "$run" "$search" "$accept" "$threshold"
  EXTRA+=(--refine-extra "$name=$OUT/reports/refine-$name")
done
echo "== Tables 5.7-5.9 and Fig. 5.5, next to the thesis' =="
COL=(); [ -n "${COL_REPORT:-}" ] && COL=(--collision "$COL_REPORT")
[ -n "${COL_VIEWS:-}" ] && COL+=(--data "$COL_VIEWS")
$BIN/evaluation table collision "${COL[@]}" --predictions "$OUT/reports/predictions" --labels "$OUT/labels.npz" \
  --refine "$OUT/reports/refine-${REFINER%%=*}" "${EXTRA[@]}" --profile "${PROFILE:-not recorded}" \
  --out "${TABLE:-$OUT/table_collision}"
