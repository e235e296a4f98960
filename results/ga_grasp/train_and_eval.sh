#!/usr/bin/env bash
# GA-Grasp: the seed 000 Table 3 modality ablation with one budget, and the shipped model.
#
# Trains three GA-Grasp networks on the train split of DATA (default data/table4-grasp, made by
# `simbench dataset generate --suite table4 --track all --scenes 50 --views 16`), identical in
# everything but the input modalities (RGB+D, D+N, RGB+D+N; the dropped group is zeroed), with
# the same steps, batch, seed and width multiplier, concurrently with one thread each; then
# scores each, and antipodal, by GraspNet AP on the test split. The RGB+D+N network is the one
# shipped in policies/ga_grasp/ (weights stored in float16 by scripts in this folder).
set -euo pipefail
cd "$(dirname "$0")/../.."
data="${DATA:-data/table4-grasp}"
work="${WORK:-runs/ga_grasp_train}"
steps="${STEPS:-1200}"
mult="${MULT:-0.25}"
mkdir -p "$work"
for mods in rgb,depth depth,normal rgb,depth,normal; do
  name="${mods//,/+}"
  OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 simbench train ga_grasp --data "$data" --out "$work/$name" \
    --steps "$steps" --batch-size 1 --width-multiplier "$mult" --modalities "$mods" --quiet \
    > "$work/$name.log" 2>&1 &
done
wait
echo "trained: $(ls -d "$work"/*/)"

# GraspNet AP on the test split (scenes 141-150 per track; the first VIEWS views of each).
views="${VIEWS:-4}"
specs="antipodal"
for name in rgb+depth depth+normal rgb+depth+normal; do
  specs="$specs,ga_grasp[weights=$work/$name/model.pt]"
done
simbench eval-ap --detector "$specs" --data "$data" --max-views "$views" \
  --out results/ga_grasp/ap_test.json | tee results/ga_grasp/ap_test.md
