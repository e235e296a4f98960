#!/usr/bin/env bash
# Regenerate antipodal-ci.json, the baseline .ci/run checks against: the CI configuration
# (antipodal, ci_suite.toml, 4 scenes x 2 trials per track) with seeds 0..23, pooled, then
# measure the gate's A/A false-alarm rate and power from the same runs.
#   experiments/make_antipodal_ci.sh [RUNS_DIR]      (default runs/ci_aa; resumable)
# Run it after an intentional change to the detector, the control, the world or the suite
# (~30 min on 2 cores). Pooling 24 seeds makes the baseline's rates precise, which is where
# the gate's power comes from; CI's own run uses a seed outside the pool (see README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-runs/ci_aa}"
runs=()
for seed in $(seq 0 23); do
  simbench run --detector antipodal --suite ci --scenes 4 --trials 2 \
    --seed "$seed" --out "$work/seed$seed" > /dev/null
  runs+=("$work/seed$seed")
done
simbench baseline "${runs[@]}" --out simbench/baselines/antipodal-ci.json
python experiments/gate_aa_power.py "${runs[@]}"
echo "runs kept in $work"
