#!/usr/bin/env bash
# The embedded end-to-end run: the longest pipeline that works today.
# Usage: pipelines/demo.sh DATA_DIR WORKERS
set -euo pipefail
DATA=${1:-data}; WORKERS=${2:-2}
BIN=.venv/bin
bash pipelines/dataset.sh col "$DATA" "$WORKERS" 32
first=$(ls "$DATA/demo/grasps"/*.h5 | head -1 | xargs -n1 basename | sed 's/\.h5$//')
$BIN/datagen show-grasps "$DATA/demo/grasps" "$first" --out "$DATA/demo/grasps_$first.png"
$BIN/datagen inspect "$DATA/demo/col"

echo "== 4. render 2 views per scene (RealSense 640x480, 20000 points, depth noise) into Zarr shards =="
$BIN/datagen render --dataset "$DATA/demo/col" --views-per-scene 2 --depth-noise \
  --out "$DATA/demo/col-views.zarr" --workers "$WORKERS"
$BIN/datagen validate "$DATA/demo/col-views.zarr"
$BIN/datagen show-view "$DATA/demo/col-views.zarr" 0 --out "$DATA/demo/col_view0.png"
echo "== 5. the embedded benchmark: novel-object scenes, GraspNet-1Billion AP of the ground-truth oracle =="
$BIN/datagen scenes --variant fork01 --split novel --scenes 8 --library "$DATA/demo/library" \
  --grasps "$DATA/demo/grasps" --out "$DATA/demo/novel" --workers "$WORKERS"
$BIN/datagen render --dataset "$DATA/demo/novel" --views-per-scene 2 --out "$DATA/demo/novel-views.zarr" --workers "$WORKERS"
$BIN/evaluation oracle --data "$DATA/demo/novel-views.zarr" --out "$DATA/demo/predictions/oracle"
$BIN/evaluation ap --split novel --data "$DATA/demo/novel-views.zarr" --predictions "$DATA/demo/predictions/oracle" \
  --out "$DATA/demo/reports/ap-oracle" --workers "$WORKERS"
echo "== 6. Collision-GraspNet (fast, CPU preset) on the COL shards vs MFCM and the occlusion-aware check, then refinement =="
RUNS="$DATA/demo/runs"
$BIN/models train --preset cpu-small-fast --data "$DATA/demo/col-views.zarr" --out "$RUNS/cgn-fast" --steps 300
$BIN/models filter --method mfcm --data "$DATA/demo/col-views.zarr" --out "$RUNS/mfcm.npz"
$BIN/models filter --method occlusion-aware --data "$DATA/demo/col-views.zarr" --out "$RUNS/occlusion.npz"
$BIN/evaluation collision --results cgn-fast="$RUNS/cgn-fast/test.npz" --results mfcm="$RUNS/mfcm.npz" \
  --results occlusion-aware="$RUNS/occlusion.npz" --out "$DATA/demo/reports/collision"
$BIN/models refine --checkpoint "$RUNS/cgn-fast" --data "$DATA/demo/col-views.zarr" --tries 100 --out "$RUNS/refined.npz"
$BIN/evaluation recheck --data "$DATA/demo/col-views.zarr" --refined "$RUNS/refined.npz" --out "$RUNS/refined-checked.npz"
$BIN/evaluation refine --results "$RUNS/refined-checked.npz" --out "$DATA/demo/reports/refine"
# The two grasp generators and the collision filter of their AP rows are the checkpoints shipped in
# checkpoints/ (trained by the `cpu` profile, `make train-cpu`; checkpoints/README.md says how each was
# made). The 300-step Collision-GraspNet above is the demo's own walk through training and refinement.
# Contact-GraspNet tops up from every centre (--s-low 0): its scores stay under the thesis' 0.19
# after a CPU budget, and AP ranks grasps by score (docs/learning.md).
CONTACT=checkpoints/contact-cpu.pt; GRASPNET=checkpoints/graspnet-cpu.pt; COLLISION=checkpoints/collision-cpu.pt
echo "== 7. Contact-GraspNet (the shipped cpu-profile checkpoint), AP on the novel scenes =="
$BIN/models predict --checkpoint "$CONTACT" --data "$DATA/demo/novel-views.zarr" --s-low 0 --out "$DATA/demo/predictions/contact"
$BIN/evaluation ap --split novel --data "$DATA/demo/novel-views.zarr" --predictions "$DATA/demo/predictions/contact" \
  --out "$DATA/demo/reports/ap-contact" --workers "$WORKERS"
for filter in mfcm cgn-fast; do  # Tables 5.1-5.2: the same predictions, collision-filtered
  check=$filter; [ "$filter" = cgn-fast ] && check="$COLLISION"
  $BIN/models predict --checkpoint "$CONTACT" --data "$DATA/demo/novel-views.zarr" --s-low 0 --collision "$check" \
    --out "$DATA/demo/predictions/contact-$filter"
  $BIN/evaluation ap --split novel --data "$DATA/demo/novel-views.zarr" --predictions "$DATA/demo/predictions/contact-$filter" \
    --out "$DATA/demo/reports/ap-contact-$filter" --workers "$WORKERS"
done
echo "== 8. the GraspNet baseline (the shipped cpu-profile checkpoint), AP with and without MFCM =="
$BIN/models predict --checkpoint "$GRASPNET" --data "$DATA/demo/novel-views.zarr" --out "$DATA/demo/predictions/graspnet"
$BIN/models predict --checkpoint "$GRASPNET" --data "$DATA/demo/novel-views.zarr" --collision mfcm \
  --out "$DATA/demo/predictions/graspnet-mfcm"
for p in graspnet graspnet-mfcm; do
  $BIN/evaluation ap --split novel --data "$DATA/demo/novel-views.zarr" --predictions "$DATA/demo/predictions/$p" \
    --out "$DATA/demo/reports/ap-$p" --workers "$WORKERS"
done
$BIN/evaluation table ap --report "graspnet=$DATA/demo/reports/ap-graspnet" \
  --report "graspnet+mfcm=$DATA/demo/reports/ap-graspnet-mfcm" \
  --report "contact-graspnet=$DATA/demo/reports/ap-contact" \
  --report "contact-graspnet + mfcm=$DATA/demo/reports/ap-contact-mfcm" \
  --report "contact-graspnet + collision-graspnet=$DATA/demo/reports/ap-contact-cgn-fast" --profile demo \
  --out "$DATA/demo/reports/table_ap"
first_view=$(ls "$DATA/demo/predictions/contact"/*.npz | head -1)
$BIN/models show --grasps "$first_view" --data "$DATA/demo/novel-views.zarr" --view 0 --out "$DATA/demo/contact_view0.png"
echo "pictures: $DATA/demo/grasps_$first.png $DATA/demo/col_scene0.png $DATA/demo/col_view0.png $DATA/demo/contact_view0.png"
