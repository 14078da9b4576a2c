#!/usr/bin/env bash
# Full env throughput vs physics-only, PPO training samples/s, and the procedural set resting on the table.
set -uo pipefail
. benchmarks/gpu/env.sh
python benchmarks/objects_cache.py --cache /tmp/ogcache --json "$OUT/objects_cache.json" 2>&1 | tail -6
python benchmarks/objects_rest.py --device cuda:0 --self-collision --json "$OUT/objects_rest.json" 2>&1 | tail -15 | tee "$OUT/objects_rest.txt"
python -m benchmarks.env --envs 1024 4096 8192 --steps 100 --objects 16 --train-envs 4096 --train-iterations 3 \
  --device cuda:0 --out "$OUT/env.jsonl" 2>&1 | grep -v '^Module' | tail -8
