#!/usr/bin/env bash
# The README's detector comparison: every built-in detector on table4 under one protocol (seed 0,
# 7 scenes per track; 5 trials, ga_grasp 10 = its issue-6 Table 4 run), one Table 4 per detector,
# and GraspNet AP on the dataset's test split (first 4 views of each test scene) where a dataset
# exists. Resumable: rerunning skips finished episodes (a run whose detector weights changed is
# refused by `simbench run`: delete that detector's run folder first).
#   experiments/make_comparison.sh [RUNS_DIR]        (default runs/compare)
# Environment: DETECTORS (space-separated, default all built-ins), TRIALS (5), GA_TRIALS (10),
# WORKERS (2), DATA (data/table4-grasp), VIEWS (4), STAGES ("runs ap", either or both).
# Writes results/compare/table4/<detector>/{report.md,table4.csv}, results/compare/table4.md and
# results/compare/ap/<detector>.{md,json}.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-runs/compare}"
dets="${DETECTORS:-oracle antipodal ga_grasp ggcnn grconvnet locnet hudr monodepth}"
stages="${STAGES:-runs ap}"
res=results/compare
if [[ " $stages " == *" runs "* ]]; then
  for d in $dets; do
    trials="${TRIALS:-5}"
    [ "$d" = ga_grasp ] && trials="${GA_TRIALS:-10}"
    simbench run --detector "$d" --suite table4 --scenes 7 --trials "$trials" --seed 0 \
      --workers "${WORKERS:-2}" --out "$out/$d" > "$out.$d.log" 2>&1 || { echo "run $d failed: see $out.$d.log"; exit 1; }
    mkdir -p "$res/table4/$d"
    cp "$out/$d/report.md" "$out/$d/table4.csv" "$res/table4/$d/"
  done
  all=(); for d in oracle antipodal ga_grasp ggcnn grconvnet locnet hudr monodepth; do
    [ -f "$out/$d/episodes.parquet" ] && all+=("$out/$d"); done
  simbench report "${all[@]}" > "$res/table4.md"
fi
data="${DATA:-data/table4-grasp}"
if [[ " $stages " == *" ap "* ]] && [ -f "$data/meta.json" ]; then
  mkdir -p "$res/ap"
  for d in $dets; do
    simbench eval-ap --detector "$d" --data "$data" --max-views "${VIEWS:-4}" \
      --out "$res/ap/$d.json" > "$res/ap/$d.md"
  done
fi
echo "wrote $res/table4/ table4.md and ap/ for: $dets"
