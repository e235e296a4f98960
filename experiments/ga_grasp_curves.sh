#!/usr/bin/env bash
# ga_grasp's learning curves: test AP against training steps (500 / 1000 / 2000 on all 39
# training scenes per track) and against training scenes (10 / 20 / 39 per track at 2000
# steps), each point its own run from scratch (the cosine schedule spans a run's --steps),
# with the shipped recipe's options (batch 1, lr 5e-4, width x 0.25; view spreading, soft
# targets and the cylinder head are the trainer's defaults). Two lanes of one thread each.
#   experiments/ga_grasp_curves.sh RUNS_DIR        then: python -m experiments.ga_grasp_curves RUNS_DIR
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:?runs folder}"
data="${DATA:-data/table4-train}"
test="${TEST:-data/table4-test}"
recipe=(-- --batch-size 1 --lr 5e-4 --width-multiplier 0.25)
mkdir -p "$out"
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
steps() {  # steps() N CSV: one steps-curve point
  python -m experiments.learning_curve --model ga_grasp --data "$data" --test "$test" \
    --steps "$1" --out "$out/steps_$1" --csv "$2" "${recipe[@]}"
}
scenes() {  # scenes() N CSV: one scenes-curve point at 2000 steps
  python -m experiments.data_curve --model ga_grasp --data "$data" --test "$test" \
    --scenes "$1" --steps 2000 --jobs 1 --out "$out/data" --csv "$2" "${recipe[@]}"
}
( steps 2000 "$out/steps_a.csv" && scenes 20 "$out/scenes_a.csv" ) > "$out/lane_a.log" 2>&1 &
( steps 500 "$out/steps_b.csv" && steps 1000 "$out/steps_b.csv" && scenes 10 "$out/scenes_b.csv" ) \
  > "$out/lane_b.log" 2>&1 &
wait
echo "done: $out"
