#!/usr/bin/env bash
# The README's detector comparison: every built-in detector on table4 (7 scenes x 5 trials per
# track, seed 0, one protocol), one Table 4 per detector, and GraspNet AP on the dataset's test
# split where a dataset exists. Resumable: rerunning skips finished episodes.
#   results/compare/make_comparison.sh [RUNS_DIR]        (default runs/compare)
# Environment: DETECTORS (space-separated, default all built-ins), TRIALS (5), WORKERS (2),
# DATA (data/table4-grasp), VIEWS (AP views per test scene, 4).
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-runs/compare}"
dets="${DETECTORS:-oracle antipodal ga_grasp ggcnn grconvnet locnet hudr monodepth}"
trials="${TRIALS:-5}"
for d in $dets; do
  simbench run --detector "$d" --suite table4 --scenes 7 --trials "$trials" --seed 0 \
    --workers "${WORKERS:-2}" --out "$out/$d" > "$out.$d.log" 2>&1 || { echo "run $d failed: see $out.$d.log"; exit 1; }
done
simbench report $(for d in $dets; do echo "$out/$d"; done) > results/compare/table4.md
data="${DATA:-data/table4-grasp}"
if [ -f "$data/meta.json" ]; then
  ap_dets=$(echo "$dets" | tr ' ' '\n' | grep -v '^oracle$' | paste -sd, -)
  simbench eval-ap --detector "$ap_dets" --data "$data" --max-views "${VIEWS:-4}" \
    --out results/compare/ap_test.json > results/compare/ap_test.md
fi
echo "wrote results/compare/table4.md${data:+ and ap_test.md}"
