#!/usr/bin/env bash
# GA-Grasp: GA-Grasp's Table 3 modality ablation (docs/references.md) with one budget.
#
# Trains three GA-Grasp networks from scratch on the train split of DATA (default
# data/table4-grasp, made by `simbench dataset generate --suite table4 --track all --scenes 50
# --views 16`), identical in everything but the input modalities (RGB+D, D+N, RGB+D+N; the
# dropped group is zeroed), with the same steps, batch, seed, width multiplier and the CLI's
# default targets and head (view spreading 15°, soft CE, cylinder grouping), concurrently with
# one thread each (2000 steps: ≈ 45 min on two cores); then scores each, and antipodal, by
# GraspNet AP on the test split with the detector's default inference, into WORK/ap_test.{md,json}
# (results/ga_grasp/ap_test*.{md,json} hold those of the two committed seeds, the seed-0 file
# with the shipped and session-5 weights evaluated alongside). The shipped network
# (simbench/policies/ga_grasp/) is not one of these: it had three stages (its model card).
set -euo pipefail
cd "$(dirname "$0")/.."
data="${DATA:-data/table4-grasp}"
work="${WORK:-runs/ga_grasp_train}"
steps="${STEPS:-2000}"
mult="${MULT:-0.25}"
seed="${SEED:-0}"   # Table 3 in the model card: SEED=0 WORK=runs/ga_abl2 and SEED=1 WORK=runs/ga_abl2_s1
mkdir -p "$work"
for mods in rgb,depth depth,normal rgb,depth,normal; do
  name="${mods//,/+}"
  OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 simbench train ga_grasp --data "$data" --out "$work/$name" \
    --steps "$steps" --batch-size 1 --width-multiplier "$mult" --modalities "$mods" --seed "$seed" --quiet \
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
  --out "$work/ap_test.json" | tee "$work/ap_test.md"
