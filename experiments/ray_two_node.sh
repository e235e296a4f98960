#!/usr/bin/env bash
# A real two-node Ray cluster on one machine (a head and a second node, each with its own CPU,
# ports and temp dir), a suite run through it with --ray-address, and the second node's raylet
# killed mid-run. Its episode must be retried on the surviving node and the tables must be the
# ones a local run writes (timing columns aside: experiments/behaviour_digest.py).
#   experiments/ray_two_node.sh [OUT]            (default runs/ray_two_node; log on stdout)
set -uo pipefail
cd "$(dirname "$0")/.."
out="${1:-runs/ray_two_node}"
rm -rf "$out"; mkdir -p "$out"
export MUJOCO_GL=egl RAY_USAGE_STATS_ENABLED=0
head_port=6390; node2_port=6391
cleanup() { ray stop --force > /dev/null 2>&1 || true; }
trap cleanup EXIT
cleanup
echo "== ray start --head (1 CPU) and a second node (1 CPU, node-manager port $node2_port)"
ray start --head --port=$head_port --num-cpus=1 --include-dashboard=false \
  --temp-dir=/tmp/simbench-ray-head --disable-usage-stats > "$out/head.log" 2>&1 || { cat "$out/head.log"; exit 1; }
ray start --address=127.0.0.1:$head_port --num-cpus=1 --node-manager-port=$node2_port \
  --object-manager-port=6392 --min-worker-port=20000 --max-worker-port=20999 \
  --resources='{"second_node": 1}' > "$out/node2.log" 2>&1 || { cat "$out/node2.log"; exit 1; }
python - <<'PY'
import ray
ray.init(address="127.0.0.1:6390", log_to_driver=False)
nodes = [n for n in ray.nodes() if n["Alive"]]
print(f"cluster: {len(nodes)} alive nodes, CPUs {[n['Resources'].get('CPU') for n in nodes]}")
ray.shutdown()
PY
echo "== simbench run --backend ray --ray-address 127.0.0.1:$head_port --workers 2"
simbench run --detector antipodal --suite ci --scenes 4 --trials 2 --seed 0 \
  --backend ray --ray-address 127.0.0.1:$head_port --workers 2 --out "$out/cluster" > "$out/run.log" 2>&1 &
run_pid=$!
# Kill the second node's raylet once a few episodes are stored (the run is then mid-way).
stored() { [ -f "$out/cluster/results.jsonl" ] && echo $(( $(wc -l < "$out/cluster/results.jsonl") - 1 )) || echo 0; }
for _ in $(seq 1 600); do
  [ "$(stored)" -ge 4 ] && break
  kill -0 $run_pid 2> /dev/null || break
  sleep 1
done
raylet=$(pgrep -f "raylet.*node_manager_port=$node2_port" | head -1)
echo "== $(stored) of 16 episodes stored; kill -9 raylet $raylet of the second node"
kill -9 "$raylet"
wait $run_pid; rc=$?
echo "== run exit status $rc"
grep -v "^\[" "$out/run.log" | tail -3
grep -i "died\|retr\|lost" "$out/run.log" | head -5
echo "== local reference run (2 workers)"
simbench run --detector antipodal --suite ci --scenes 4 --trials 2 --seed 0 \
  --workers 2 --out "$out/local" > "$out/local.log" 2>&1
python experiments/behaviour_digest.py "$out/cluster" "$out/local" | sed "s|$out/||"
a=$(python experiments/behaviour_digest.py "$out/cluster" | cut -d' ' -f1)
b=$(python experiments/behaviour_digest.py "$out/local" | cut -d' ' -f1)
[ "$a" = "$b" ] && echo "== tables identical: yes" || echo "== tables identical: NO"
