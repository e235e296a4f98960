#!/usr/bin/env bash
# Regenerate antipodal-ci.json, the baseline .ci/run checks against: the CI configuration
# (antipodal, ci_suite.toml, 4 scenes x 2 trials per track) with seeds 0..10, pooled.
# Run it after an intentional change to the detector, the control or the world (~15 min on
# 2 cores). Seed 0 is the configuration CI reruns; the other seeds make the baseline's rate
# precise, which is where the gate's power comes from.
set -euo pipefail
cd "$(dirname "$0")/../.."
work="${1:-$(mktemp -d)}"
runs=()
for seed in 0 1 2 3 4 5 6 7 8 9 10; do
  simbench run --detector antipodal --suite results/baselines/ci_suite.toml --scenes 4 --trials 2 \
    --seed "$seed" --out "$work/seed$seed" > /dev/null
  runs+=("$work/seed$seed")
done
simbench baseline "${runs[@]}" --out results/baselines/antipodal-ci.json
echo "runs kept in $work"
