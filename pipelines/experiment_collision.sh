#!/usr/bin/env bash
# The Collision-GraspNet experiment (thesis Tables 5.7-5.9) on a larger COL set than the demo's:
# scenes from the benchmark library (data/bench, see benchmarks/bench_scenes.py), held-out scenes,
# learned models side by side with MFCM and the occlusion-aware check, then refinement.
# Usage: pipelines/experiment_collision.sh DATA_DIR WORKERS SCENES FAST_STEPS SMALL_STEPS
set -euo pipefail
DATA=${1:-data}; WORKERS=${2:-2}; SCENES=${3:-160}; FAST_STEPS=${4:-2000}; SMALL_STEPS=${5:-300}
BIN=.venv/bin; EXP="$DATA/exp"
[ -d "$DATA/bench/grasps" ] || .venv/bin/python benchmarks/bench_fixtures.py "$DATA/bench"
$BIN/datagen scenes --variant col --scenes "$SCENES" --library "$DATA/bench/library" --grasps "$DATA/bench/grasps" \
  --out "$EXP/col" --workers "$WORKERS"
$BIN/datagen render --dataset "$EXP/col" --views-per-scene 2 --depth-noise --out "$EXP/col-views.zarr" --workers "$WORKERS"
$BIN/models train --preset cpu-small-fast --data "$EXP/col-views.zarr" --out "$EXP/runs/cpu-small-fast" --steps "$FAST_STEPS"
$BIN/models train --preset cpu-small --data "$EXP/col-views.zarr" --out "$EXP/runs/cpu-small" --steps "$SMALL_STEPS" --max-test 600
$BIN/models filter --method mfcm --data "$EXP/col-views.zarr" --out "$EXP/runs/mfcm.npz"
$BIN/models filter --method occlusion-aware --data "$EXP/col-views.zarr" --out "$EXP/runs/occlusion.npz"
$BIN/evaluation collision --results cpu-small-fast="$EXP/runs/cpu-small-fast/test.npz" \
  --results cpu-small="$EXP/runs/cpu-small/test.npz" --results mfcm="$EXP/runs/mfcm.npz" \
  --results occlusion-aware="$EXP/runs/occlusion.npz" --out "$EXP/reports/collision"
for search in random greedy; do
  $BIN/models refine --checkpoint "$EXP/runs/cpu-small-fast" --data "$EXP/col-views.zarr" --tries 100 --search $search \
    --out "$EXP/runs/refined-$search.npz" --max-test 2000
  $BIN/evaluation recheck --data "$EXP/col-views.zarr" --refined "$EXP/runs/refined-$search.npz" --out "$EXP/runs/checked-$search.npz"
  $BIN/evaluation refine --results "$EXP/runs/checked-$search.npz" --out "$EXP/reports/refine-$search"
done
# one committed report of the whole experiment (write_report: commit, CPU, cores, load, command)
.venv/bin/python benchmarks/experiment_collision_report.py "$EXP" "${REPORT:-reports/experiment_collision.json}" \
  "$DATA" "$WORKERS" "$SCENES" "$FAST_STEPS" "$SMALL_STEPS"
